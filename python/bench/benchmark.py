"""The benchmark: off-NAC against the methods a user would use instead, on standard tasks,
counted in environment steps (``docs/benchmarks.md`` has the protocol and the results).

    python python/bench/benchmark.py run --out DIR [--tasks ...] [--methods ...] [--runs 20]
        [--master-seed S] [--jobs 2] [--shard I/N] [--smoke] [--settings FILE]
    python python/bench/benchmark.py tune --out DIR [--tasks ...] [--methods ...] [--jobs 2]
    python python/bench/benchmark.py table DIR

``cargo xtask benchmark`` runs this script in the project's Python environment and computes
the summaries, intervals and figures from the per-run tables it writes.

The protocol is the one of ``peers.py`` (imported from there, so that the project's methods
and the peers are scored by the same code): evaluations of the deterministic policy every
``eval_every`` learning steps, 10 episodes on reset seeds 10,000-10,009, ``steps_to_threshold``
the learning steps of the first evaluation at or above the task's threshold. The crank course
is scored by its own first pass instead (the paper's measure): the learning steps up to and
including the learning episode in which the robot first passes the exit.

Every method of a task sees the same observations through the same feature map
(:data:`TASKS`): the observation is clipped to a fixed box and mapped by
``offnac.features.FeatureMap``; the project's agents get the box as their observation space
(``normalise=False``), the peers the features themselves.

Runs are files ``DIR/runs/<task>/<method>/<candidate>/seed-<seed>.json``, written atomically;
a run whose file exists is not run again (the command is resumable), and ``--shard I/N``
takes every N-th run from the I-th (0-based), for job arrays. Every run's seed is the same for
every method (runs are paired by seed).
"""

from __future__ import annotations

import argparse
import csv
import functools
import hashlib
import json
import math
import os
import subprocess
import sys
import time
from dataclasses import dataclass, field
from multiprocessing import Pool
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
import peers  # noqa: E402  (the shared protocol: evaluate, Record, make_row)

ROOT = Path(__file__).resolve().parents[2]
PEER_PYTHON = ROOT / "target" / "bench-venv" / "bin" / "python"


@dataclass(frozen=True)
class Task:
    """A task of the benchmark: its learning budget, evaluation period and feature map."""

    name: str
    threshold: float
    steps: int
    eval_every: int
    features: dict[str, Any]
    #: The crank course: episodes of the paper's protocol instead of steps.
    paper_episodes: int = 0


#: The tasks, their budgets and feature maps, chosen once per task (``docs/benchmarks.md``):
#: linear features where a linear policy can solve the task, a coupled Fourier basis of order
#: 3 where it cannot (the mountain cars need the sign of the velocity against the position,
#: Pendulum a swing-up).
#: A Gymnasium task's threshold and observation box are the shared protocol's
#: (``peers.TASKS``, ``peers.task_box``).
def _gymnasium(name: str, steps: int, eval_every: int, features: dict[str, Any]) -> Task:
    return Task(name, peers.TASKS[name], steps, eval_every, features)


TASKS: dict[str, Task] = {
    "CartPole-v1": _gymnasium("CartPole-v1", 100_000, 1_000, {"name": "linear"}),
    "Acrobot-v1": _gymnasium("Acrobot-v1", 100_000, 2_000, {"name": "linear"}),
    "MountainCar-v0": _gymnasium("MountainCar-v0", 200_000, 5_000, {"name": "fourier", "order": 3}),
    "Pendulum-v1": _gymnasium("Pendulum-v1", 200_000, 5_000, {"name": "fourier", "order": 3}),
    "MountainCarContinuous-v0": _gymnasium(
        "MountainCarContinuous-v0", 200_000, 5_000, {"name": "fourier", "order": 3}
    ),
    # Table 1's task and policy: the four-parameter flat CPG policy on the crank course, with
    # the paper's continuation of episodes; budget 100 learning episodes.
    "CrankCourse": Task("CrankCourse", 1.0, 0, 0, {"name": "cpg-four"}, paper_episodes=100),
}

#: The methods: the project's agents (``offnac.agents``), CMA-ES (the ``cma`` package over the
#: same policy parameters) and the peers of ``peers.py`` (their own environment).
OURS = ("off-nac", "on-nac", "on-nac-beta0", "reinforce", "gpomdp", "enac")
#: ``mushroom-gpomdp-padded`` is MushroomRL's GPOMDP with its time-dependent baseline over
#: every episode (``peers.py``; not the library's code): the library's own averages over the
#: episodes still running, which is biased and gives a zero gradient where every step pays the
#: same (``docs/benchmarks.md``).
METHODS = OURS + ("cma-es", "mushroom-reinforce", "mushroom-gpomdp", "mushroom-gpomdp-padded", "mushroom-enac",
                  "sb3-ppo")

#: Each method's tuning grid (the same number of candidates, 8, for every tuned method):
#: the step rule and its alpha for the gradient methods, the initial spread and the population
#: for CMA-ES, the optimiser's step and the batch for MushroomRL. PPO runs at its defaults.
GRIDS: dict[str, list[dict[str, Any]]] = {
    **{
        m: [{"step": s, "alpha": a} for s in ("fisher", "normalised") for a in (0.03, 0.1, 0.3, 1.0)]
        for m in OURS
    },
    "cma-es": [{"sigma0": s, "popsize_factor": p} for s in (0.1, 0.3, 1.0, 3.0) for p in (1, 2)],
    **{
        f"mushroom-{m}": [
            {"optimizer": "adaptive", "alpha": a, "episodes_per_fit": k}
            for a in (1e-3, 1e-2, 1e-1, 1.0) for k in (10, 25)
        ]
        for m in ("reinforce", "gpomdp", "gpomdp-padded", "enac")
    },
    "sb3-ppo": [{}],
}

#: The methods whose crank-course constants are the protocol's tuned profile of the paper's
#: tables (tuned there on the same successive-halving budget), not this benchmark's grid.
PROFILED = ("off-nac", "on-nac", "on-nac-beta0")

#: The constants every run of a method has besides its candidate's.
FIXED: dict[str, dict[str, Any]] = {
    "on-nac": {"beta": 0.9},
    "on-nac-beta0": {"beta": 0.0},
}


def candidate_label(settings: dict[str, Any]) -> str:
    """A short, stable name of a candidate's settings (its directory)."""
    if not settings:
        return "defaults"
    text = json.dumps(settings, sort_keys=True)
    readable = "_".join(f"{k}-{v}" for k, v in sorted(settings.items()))
    return readable if len(readable) <= 60 else hashlib.sha256(text.encode()).hexdigest()[:16]


def run_seed(master_seed: int, task: str, run: int) -> int:
    """The seed of run ``run`` of every method on ``task``: the same for every method, so
    that runs pair by seed."""
    digest = hashlib.sha256(f"{master_seed}/{task}/{run}".encode()).digest()
    return int.from_bytes(digest[:8], "little") >> 1


# --------------------------------------------------------------------------------------------
# Environments and features


class FixedBox(gym.ObservationWrapper):
    """The observation clipped to the task's fixed box, which becomes its observation space."""

    def __init__(self, env: gym.Env, low: np.ndarray, high: np.ndarray) -> None:
        super().__init__(env)
        self.low, self.high = low, high
        self.observation_space = gym.spaces.Box(low, high, dtype=np.float64)

    def observation(self, observation: Any) -> np.ndarray:
        return np.clip(np.asarray(observation, dtype=np.float64), self.low, self.high)


def make_env(task: Task) -> gym.Env:
    """The task's environment with its observation clipped to the protocol's box, which the
    project's agents take as their observation space (``normalise=False``)."""
    low, high = peers.task_box(task.name)
    return FixedBox(gym.make(task.name), low, high)


# --------------------------------------------------------------------------------------------
# The project's methods


def agent_class(method: str):
    from offnac import agents

    return {
        "off-nac": agents.OffNAC,
        "on-nac": agents.OnNAC,
        "on-nac-beta0": agents.OnNAC,
        "reinforce": agents.Reinforce,
        "gpomdp": agents.GPOMDP,
        "enac": agents.ENAC,
    }[method]


def run_ours(task: Task, method: str, seed: int, settings: dict[str, Any], steps: int,
             stop: bool = False) -> dict[str, Any]:
    """One run of a project agent under the protocol; with ``stop``, learning ends at the
    first evaluation that reaches the threshold (the tuning's runs: the rest of the budget
    cannot change their rank)."""
    if task.paper_episodes:
        return run_crank(task, method, seed, settings, stop)
    constants = {**FIXED.get(method, {}), **settings}
    env, eval_env = make_env(task), make_env(task)
    agent = agent_class(method)(env, features=task.features, normalise=False, seed=seed, **constants)
    record = peers.Record(task.name)
    act = lambda obs: agent.predict(obs, deterministic=True)[0]  # noqa: E731
    done = 0
    for point in peers.evaluation_points(steps, task.eval_every):
        agent.learn(point - done)
        done = point
        if record.evaluate(point, eval_env, act) and stop:
            break
    return peers.make_row(
        task.name, method, "offnac", seed, record, record.learning_seconds(), agent.num_timesteps,
        settings=constants,
    )


def run_crank(task: Task, method: str, seed: int, constants: dict[str, Any], stop: bool = False) -> dict[str, Any]:
    """One run on the crank course under the paper's protocol: ``paper_episodes`` learning
    episodes from the start of Table 1's run ``seed``; the threshold is the first pass."""
    from offnac import agents

    clock = time.perf_counter()
    if method in PROFILED:
        # The protocol's tuned constants of Table 1 (`docs/protocol.md`), as `reproduce` runs them.
        agent = agents.OffNAC.paper(method, seed=seed) if method == "off-nac" else agents.OnNAC.paper(method, seed=seed)
        constants = {"profile": "tuned"}
    else:
        agent = agent_class(method).paper(seed=seed, **constants)
    steps_to_pass = None
    curve = []
    for _ in range(task.paper_episodes):
        agent.learn_episodes(1)
        r = agent.log[-1]
        if steps_to_pass is None and r["successes"] > 0:
            steps_to_pass = agent.num_timesteps
        curve.append((agent.num_timesteps, float(r["successes"])))
        if stop and steps_to_pass is not None:
            break
    seconds = time.perf_counter() - clock
    return {
        "task": task.name, "method": method, "library": "offnac", "seed": int(seed),
        "steps_to_threshold": steps_to_pass, "reached": steps_to_pass is not None,
        "final_return": float(sum(r["successes"] for r in agent.log[-10:])) / 10.0,
        "seconds": seconds, "env_steps": agent.num_timesteps, "curve": curve, "settings": constants,
    }


def run_cma(task: Task, seed: int, settings: dict[str, Any], steps: int, stop: bool = False) -> dict[str, Any]:
    """CMA-ES (the ``cma`` package) over the parameters of the same linear policy: each
    candidate is scored by one episode of its deterministic policy on the learning
    environment (every step counted); evaluations are of the distribution's mean."""
    import cma

    from offnac import agents

    if task.paper_episodes:
        raise ValueError("CMA-ES on the crank course is not part of the benchmark")
    env, eval_env = make_env(task), make_env(task)
    # An agent as the policy: the same features and parametrisation as every other method.
    policy = agents.Reinforce(env, features=task.features, normalise=False, seed=seed)
    theta0 = policy.theta
    # A Gaussian's log standard deviations do not act in a deterministic rollout.
    free = len(theta0) if isinstance(env.action_space, gym.spaces.Discrete) else len(theta0) - env.action_space.shape[0]
    rng = np.random.default_rng(seed)
    options = {"seed": int(rng.integers(1, 2**31 - 1)), "verbose": -9}
    default_pop = 4 + int(3 * math.log(max(free, 1)))
    options["popsize"] = default_pop * int(settings.get("popsize_factor", 1))
    es = cma.CMAEvolutionStrategy(np.asarray(theta0[:free]), float(settings["sigma0"]), options)
    record = peers.Record(task.name)
    points = peers.evaluation_points(steps, task.eval_every)
    taken, next_point, episode = 0, 0, 0

    def act(obs):
        return policy.predict(obs, deterministic=True)[0]

    def set_theta(x):
        theta = np.array(theta0, dtype=np.float64)
        theta[:free] = x
        policy._native.set_theta(theta.tolist())

    while next_point < len(points):
        candidates = es.ask()
        costs = []
        for x in candidates:
            set_theta(x)
            obs, _ = env.reset(seed=int(rng.integers(2**31)))
            total, done = 0.0, False
            while not done and next_point < len(points):
                obs, reward, terminated, truncated, _ = env.step(act(obs))
                total += float(reward)
                taken += 1
                done = terminated or truncated
                if taken == points[next_point]:
                    set_theta(es.mean)
                    reached = record.evaluate(taken, eval_env, act)
                    set_theta(x)
                    next_point = len(points) if (reached and stop) else next_point + 1
            costs.append(-total)
            episode += 1
        if len(costs) == len(candidates):
            es.tell(candidates, costs)
    return peers.make_row(
        task.name, "cma-es", "cma", seed, record, record.learning_seconds(), taken,
        settings=dict(settings, popsize=options["popsize"]),
    )


def run_peer(task: Task, method: str, seed: int, settings: dict[str, Any], steps: int, out: Path,
             stop: bool = False) -> dict[str, Any]:
    """A peer's run in its own environment (``scripts/bench-peers-env.sh``)."""
    if not PEER_PYTHON.exists():
        raise RuntimeError(f"{PEER_PYTHON} is missing: run scripts/bench-peers-env.sh for the peers")
    if task.paper_episodes:
        raise ValueError(f"{method} on the crank course is not part of the benchmark")
    peer = method.split("-", 1)[1]
    peer = {"ppo": "ppo"}.get(peer, peer)
    cmd = [str(PEER_PYTHON), str(Path(__file__).with_name("peers.py")), "--task", task.name, "--method", peer,
           "--seed", str(seed), "--steps", str(steps), "--eval-every", str(task.eval_every), "--out", str(out),
           "--features", json.dumps(task.features)]
    for key, flag in (("alpha", "--alpha"), ("episodes_per_fit", "--episodes-per-fit"), ("optimizer", "--optimizer")):
        if key in settings:
            cmd += [flag, str(settings[key])]
    if stop:
        cmd.append("--stop-at-threshold")
    subprocess.run(cmd, check=True, stdout=subprocess.DEVNULL)
    row = json.loads(out.read_text())
    row["method"], row["settings"] = method, settings
    return row


# --------------------------------------------------------------------------------------------
# The run store


@dataclass(frozen=True)
class RunSpec:
    task: str
    method: str
    settings: tuple[tuple[str, Any], ...]
    seed: int
    steps: int
    path: str
    #: Stop at the first evaluation that reaches the threshold (the tuning's runs).
    stop: bool = False

    def settings_dict(self) -> dict[str, Any]:
        return dict(self.settings)


def is_done(spec: RunSpec) -> bool:
    """Whether the run's file exists; a file of the same run under another evaluation period,
    budget or stopping rule is refused (remove it to rerun), never reused."""
    path = Path(spec.path)
    if not path.exists():
        return False
    done = json.loads(path.read_text())
    task = TASKS[spec.task]
    expected = {"eval_every": task.eval_every, "budget": spec.steps if not task.paper_episodes else None,
                "stopped_at_threshold": spec.stop}
    found = {k: done.get(k) for k in expected}
    if found != expected:
        raise RuntimeError(f"{path}: a run of {found}, not {expected} as the plan says; remove it to rerun")
    return True


def run_one(spec: RunSpec) -> str:
    """Runs ``spec`` unless its file exists; returns its path."""
    path = Path(spec.path)
    if is_done(spec):
        return spec.path
    path.parent.mkdir(parents=True, exist_ok=True)
    task, settings = TASKS[spec.task], spec.settings_dict()
    if spec.method in OURS:
        row = run_ours(task, spec.method, spec.seed, settings, spec.steps, spec.stop)
    elif spec.method == "cma-es":
        row = run_cma(task, spec.seed, settings, spec.steps, spec.stop)
    else:
        # The peer's own output, named so that no table takes it for a run file.
        row = run_peer(task, spec.method, spec.seed, settings, spec.steps, path.with_suffix(".peer"), spec.stop)
    row["stopped_at_threshold"] = spec.stop
    row["budget"] = spec.steps if not task.paper_episodes else None
    row["eval_every"] = task.eval_every
    row["revision"] = revision()
    tmp = path.with_suffix(".tmp")
    tmp.write_text(json.dumps(row, indent=1))
    os.replace(tmp, path)
    return spec.path


@functools.lru_cache(maxsize=1)
def revision() -> str:
    """The code revision, read once per process (the tree does not change under a run)."""
    try:
        rev = subprocess.run(["git", "-C", str(ROOT), "rev-parse", "--short=12", "HEAD"],
                             capture_output=True, text=True, check=True).stdout.strip()
        dirty = subprocess.run(["git", "-C", str(ROOT), "status", "--porcelain", "--untracked-files=no"],
                               capture_output=True, text=True, check=True).stdout.strip()
        return rev + ("-dirty" if dirty else "")
    except (OSError, subprocess.CalledProcessError):
        return "unknown"


def execute(specs: list[RunSpec], jobs: int, shard: tuple[int, int]) -> None:
    """Runs a share of ``specs`` with ``jobs`` processes, printing progress."""
    index, count = shard
    mine = [s for k, s in enumerate(specs) if k % count == index]
    todo = [s for s in mine if not is_done(s)]
    print(f"{len(mine)} runs in this share, {len(mine) - len(todo)} already done", flush=True)
    clock = time.perf_counter()
    if not todo:
        return
    with Pool(max(1, jobs)) as pool:
        for k, _ in enumerate(pool.imap_unordered(run_one, todo), 1):
            elapsed = time.perf_counter() - clock
            print(f"[{k}/{len(todo)}] {elapsed:.0f} s, about {elapsed / k * (len(todo) - k):.0f} s left", flush=True)


def settings_key(settings: dict[str, Any]) -> tuple[tuple[str, Any], ...]:
    return tuple(sorted(settings.items()))


def specs_for(out: Path, study: str, task: str, method: str, settings: dict[str, Any], seeds: list[int],
              steps: int) -> list[RunSpec]:
    label = candidate_label(settings)
    return [
        RunSpec(task, method, settings_key(settings), seed, steps,
                str(out / study / task / method / label / f"seed-{seed}.json"), stop=study == "tune")
        for seed in seeds
    ]


# --------------------------------------------------------------------------------------------
# Tuning: successive halving on training seeds


def objective(rows: list[dict[str, Any]], budget: int) -> tuple[float, float, float]:
    """A candidate's score, larger better: the share of runs that reach the threshold, then
    fewer learning steps to it (a run that does not reach it counts the whole budget), then
    the mean final return."""
    reached = sum(r["reached"] for r in rows) / len(rows)
    steps = np.mean([r["steps_to_threshold"] if r["reached"] else budget for r in rows])
    final = np.mean([r["final_return"] for r in rows])
    return (reached, -float(steps), float(final))


def tune(out: Path, tasks: list[str], methods: list[str], jobs: int, first_runs: int, rounds: int,
         steps_scale: float) -> None:
    """Successive halving per method and task: every candidate gets ``first_runs`` runs on
    training seeds (master seed 0), the better half goes on with twice as many new runs, for
    ``rounds`` rounds; the choice is written to ``OUT/tune/choices.json``."""
    choices_path = out / "tune" / "choices.json"
    choices = json.loads(choices_path.read_text()) if choices_path.exists() else {}
    for task_name in tasks:
        task = TASKS[task_name]
        steps = max(1, int(task.steps * steps_scale))
        for method in methods:
            if task.paper_episodes and method not in OURS:
                continue
            if task.paper_episodes and method in PROFILED:
                # Tuned by the protocol of the paper's tables (`docs/protocol.md`).
                choices.setdefault(task_name, {})[method] = {"settings": {"profile": "tuned"}, "rounds": []}
                continue
            grid = GRIDS[method]
            alive = list(range(len(grid)))
            used = 0
            history = []
            for r in range(rounds):
                n = first_runs * 2**r
                seeds = [run_seed(0, task_name, used + k) for k in range(n)]
                specs = [s for c in alive for s in specs_for(out, "tune", task_name, method, grid[c], seeds, steps)]
                print(f"tune {task_name} {method}: round {r + 1}, {len(alive)} candidates x {n} runs", flush=True)
                execute(specs, jobs, (0, 1))
                used += n
                scores = {}
                for c in alive:
                    rows = []
                    for k in range(used):
                        seed = run_seed(0, task_name, k)
                        p = out / "tune" / task_name / method / candidate_label(grid[c]) / f"seed-{seed}.json"
                        rows.append(json.loads(p.read_text()))
                    scores[c] = objective(rows, steps if not task.paper_episodes else 10**9)
                history.append({str(grid[c]): scores[c] for c in alive})
                alive = sorted(alive, key=lambda c: scores[c], reverse=True)
                if len(alive) == 1:
                    break
                alive = alive[: max(1, len(alive) // 2)]
            choices.setdefault(task_name, {})[method] = {"settings": grid[alive[0]], "rounds": history,
                                                         "revision": revision()}
            choices_path.parent.mkdir(parents=True, exist_ok=True)
            choices_path.write_text(json.dumps(choices, indent=1, sort_keys=True))


# --------------------------------------------------------------------------------------------
# Tables

RUN_COLUMNS = ["task", "method", "library", "candidate", "seed", "steps_to_threshold", "final_return",
               "reached", "seconds", "env_steps", "budget", "revision"]


def write_tables(out: Path, study: str = "runs") -> list[Path]:
    """``OUT/<task>-runs.csv`` (one row per run) and ``OUT/<task>-curves.csv`` (one row per
    evaluation) from the run files of ``OUT/<study>/``."""
    written = []
    base = out / study
    if not base.exists():
        return written
    for task_dir in sorted(p for p in base.iterdir() if p.is_dir()):
        rows, curves = [], []
        for path in sorted(task_dir.glob("*/*/seed-*.json")):
            row = json.loads(path.read_text())
            candidate = path.parent.name
            rows.append({**{k: row.get(k) for k in RUN_COLUMNS}, "candidate": candidate})
            for steps, value in row["curve"]:
                curves.append({"task": row["task"], "method": row["method"], "seed": row["seed"],
                               "env_steps": steps, "value": value})
        for name, columns, data in ((f"{task_dir.name}-runs.csv", RUN_COLUMNS, rows),
                                    (f"{task_dir.name}-curves.csv", ["task", "method", "seed", "env_steps", "value"],
                                     curves)):
            path = out / name
            with open(path, "w", newline="") as f:
                w = csv.DictWriter(f, fieldnames=columns)
                w.writeheader()
                for r in data:
                    w.writerow({k: _cell(r[k]) for k in columns})
            written.append(path)
    return written


def _cell(value: Any) -> Any:
    """A CSV cell: empty for None, true/false for a flag (as Rust's csv reader reads them)."""
    if value is None:
        return ""
    if isinstance(value, (bool, np.bool_)):
        return "true" if value else "false"
    return value


# --------------------------------------------------------------------------------------------
# The command line


def parse_shard(text: str) -> tuple[int, int]:
    try:
        i, n = (int(v) for v in text.split("/"))
    except ValueError:
        raise argparse.ArgumentTypeError(f"--shard takes I/N, got {text!r}") from None
    if not (n >= 1 and 0 <= i < n):
        raise argparse.ArgumentTypeError(f"--shard I/N needs 0 <= I < N, got {text!r}")
    return i, n


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    sub = parser.add_subparsers(dest="command", required=True)
    for name in ("run", "tune"):
        p = sub.add_parser(name)
        p.add_argument("--out", type=Path, required=True)
        p.add_argument("--tasks", nargs="+", default=list(TASKS), choices=list(TASKS))
        p.add_argument("--methods", nargs="+", default=list(METHODS), choices=list(METHODS))
        p.add_argument("--jobs", type=int, default=2)
        p.add_argument("--steps-scale", type=float, default=1.0,
                       help="a fraction of each task's budget (a smoke test; the protocol's is 1)")
    run = sub.choices["run"]
    run.add_argument("--runs", type=int, default=20)
    run.add_argument("--master-seed", type=int, default=2026)
    run.add_argument("--shard", type=parse_shard, default=(0, 1))
    run.add_argument("--choices", type=Path, help="the tuning's choices.json (default: each method's first candidate)")
    t = sub.choices["tune"]
    t.add_argument("--first-runs", type=int, default=4)
    t.add_argument("--rounds", type=int, default=3)
    table = sub.add_parser("table")
    table.add_argument("out", type=Path)
    args = parser.parse_args(argv)

    if args.command == "table":
        for p in write_tables(args.out):
            print(p)
        return 0
    if args.jobs < 1:
        parser.error("--jobs must be at least 1")
    if not (0 < args.steps_scale <= 1):
        parser.error("--steps-scale must be in (0, 1]")
    if args.command == "tune":
        if args.first_runs < 1 or args.rounds < 1:
            parser.error("--first-runs and --rounds must be at least 1")
        tune(args.out, args.tasks, args.methods, args.jobs, args.first_runs, args.rounds, args.steps_scale)
        return 0
    if args.runs < 1:
        parser.error("--runs must be at least 1")
    choices = json.loads(args.choices.read_text()) if args.choices else {}
    specs = []
    for task_name in args.tasks:
        task = TASKS[task_name]
        steps = max(1, int(task.steps * args.steps_scale))
        seeds = [run_seed(args.master_seed, task_name, k) for k in range(args.runs)]
        for method in args.methods:
            if task.paper_episodes and method not in OURS:
                continue
            chosen = choices.get(task_name, {}).get(method, {}).get("settings")
            if task.paper_episodes and method in PROFILED:
                chosen = {"profile": "tuned"}
            specs += specs_for(args.out, "runs", task_name, method, chosen if chosen is not None else GRIDS[method][0],
                               seeds, steps)
    execute(specs, args.jobs, args.shard)
    if args.shard == (0, 1):
        for p in write_tables(args.out):
            print(p)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
