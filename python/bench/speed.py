"""Speed of the Python package, each figure beside a baseline measured in the same run.

    python python/bench/speed.py [--out target/python-speed.json] [--quick]

Measured (best of --repeats interleaved rounds; every round is kept in the JSON):

1. one environment stepped from Python, bare (``env.unwrapped``) and as ``gymnasium.make``
   returns it (TimeLimit, OrderEnforcing, PassiveEnvChecker), against the same task stepped
   in a Rust loop (``offnac._native.rust_step_seconds``): the binding's overhead is the ratio
   of the Rust rate to the Python rate;
2. the native vector form, N sub-environments on 1 and on 2 threads, against the single
   environment's rate (the target: 2 threads at least 1.7x one bare environment), and the
   same vector steps in a Rust loop (``offnac._native.rust_vector_seconds``, the same shares
   on the same threads without Python or numpy), so that a missing speed-up can be placed:
   in the threads themselves or in the Python side of a step. For every vector round the
   CPUs the process had and the CPUs the rest of the machine used meanwhile are kept;
   2 threads can only reach 2x when the first is near 2 and the second near 0;
3. the batch critic, off-policy LSTDQ(lambda) with traces, q = 64, N = 150,000 samples
   (50 trajectories of 3000 steps), against numpy's own vectorised LSTDQ(0) on the same data
   (stacked beforehand), both on one thread (OPENBLAS_NUM_THREADS=1 unless set).

The settings (versions, git revision, machine, load, BLAS, environment variables) are written
with the numbers; this is a benchmark script, not a test.
"""

from __future__ import annotations

import argparse
import json
import os

# numpy's BLAS on one thread, like the Rust critic, unless the caller says otherwise: on this
# two-core machine shared with other jobs, OpenBLAS on two threads spins and took seconds for
# the product that one thread does in about 60 ms. Set before numpy is imported.
os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")
import platform
import subprocess
import sys
import time
from pathlib import Path

import gymnasium as gym
import numpy as np

import offnac
from offnac import _native
from offnac.critics import Critic

ENV_ID = "offnac:OffNac/CrankCourse-v0"
# One impulse every 40 steps, the rest omega0: the simulator does the same work either way.
ACTIONS = [1] + [0] * 39


def git_revision() -> str:
    try:
        root = Path(__file__).resolve().parents[2]
        out = subprocess.run(["git", "rev-parse", "HEAD"], cwd=root, capture_output=True, text=True, check=True)
        dirty = subprocess.run(["git", "status", "--porcelain"], cwd=root, capture_output=True, text=True, check=True)
        return out.stdout.strip() + ("-dirty" if dirty.stdout.strip() else "")
    except (OSError, subprocess.CalledProcessError):
        return "unknown"


def read_text(path: str) -> str | None:
    try:
        return Path(path).read_text().strip()
    except OSError:
        return None


def settings(args: argparse.Namespace) -> dict:
    blas = {}
    try:
        config = np.show_config(mode="dicts")
        blas = config.get("Build Dependencies", {}).get("blas", {})
    except (TypeError, AttributeError):
        pass
    return {
        "git_revision": git_revision(),
        "python": sys.version,
        "numpy": np.__version__,
        "gymnasium": gym.__version__,
        "offnac": offnac.__version__,
        "platform": platform.platform(),
        "processor": platform.processor(),
        "cpu_count": os.cpu_count(),
        "load_average_at_start": os.getloadavg(),
        # The scheduling priority (a run given priority over other jobs says so here).
        "nice": os.nice(0),
        "autogroup": read_text("/proc/self/autogroup"),
        "numpy_blas": blas,
        "environment": {k: os.environ.get(k) for k in ("OPENBLAS_NUM_THREADS", "OPENBLAS_CORETYPE", "OPENBLAS_L2_SIZE", "OMP_NUM_THREADS")},
        "arguments": vars(args),
        "actions": "impulse every 40th step, omega0 otherwise",
    }


def python_env_seconds(env: gym.Env, steps: int, seed: int) -> float:
    env.reset(seed=seed)
    step = env.step
    actions = ACTIONS
    n = len(actions)
    begin = time.perf_counter()
    for t in range(steps):
        _, _, terminated, truncated, _ = step(actions[t % n])
        if terminated or truncated:
            env.reset()
    return time.perf_counter() - begin


def machine_busy_seconds() -> float | None:
    """CPU seconds the whole machine has spent busy since boot (Linux's /proc/stat), or None."""
    try:
        with open("/proc/stat") as f:
            fields = [int(x) for x in f.readline().split()[1:]]
    except (OSError, ValueError):
        return None
    idle = fields[3] + fields[4]  # idle and iowait
    return (sum(fields[:8]) - idle) / os.sysconf("SC_CLK_TCK")


class CpuShare:
    """The CPUs this process had over a timed section (its CPU time over the wall time: near
    2 when two threads really ran at once, near 1 when the machine gave it one core), and the
    CPUs every other process of the machine used meanwhile (None off Linux)."""

    def __enter__(self) -> "CpuShare":
        self.machine = machine_busy_seconds()
        self.cpu = time.process_time()
        self.begin = time.perf_counter()
        return self

    def __exit__(self, *exc) -> None:
        self.elapsed = time.perf_counter() - self.begin
        own = time.process_time() - self.cpu
        self.cpus = own / self.elapsed
        machine = machine_busy_seconds()
        self.other_cpus = None
        if self.machine is not None and machine is not None:
            self.other_cpus = max(0.0, (machine - self.machine - own) / self.elapsed)


def vector_seconds(num_envs: int, threads: int, steps: int, seed: int) -> CpuShare:
    """Wall time of `steps` vector steps through ``gymnasium.make_vec``, with the CPU shares."""
    env = gym.make_vec(ENV_ID, num_envs=num_envs, num_threads=threads)
    env.reset(seed=seed)
    batches = [np.full(num_envs, a, dtype=np.int64) for a in ACTIONS]
    with CpuShare() as share:
        for t in range(steps):
            env.step(batches[t % len(batches)])
    env.close()
    return share


def rust_vector_seconds(num_envs: int, threads: int, steps: int, seed: int) -> CpuShare:
    """The same vector steps in a Rust loop; `steps_s` is the time of the steps alone (the
    CPU shares include making the sub-environments and their first reset)."""
    with CpuShare() as share:
        share.steps_s = _native.rust_vector_seconds(
            "first_straight", seed, num_envs, threads, 3000, steps, ACTIONS
        )
    return share


def critic_data(q: int, trajectories: int, length: int, seed: int) -> list[dict]:
    rng = np.random.default_rng(seed)
    data = []
    for _ in range(trajectories):
        data.append({
            "features": rng.normal(size=(length + 1, q)),
            "rewards": rng.normal(size=length),
            "rho": rng.uniform(0.5, 1.5, size=length + 1),
        })
    return data


def offnac_critic_seconds(data: list[dict], gamma: float, lam: float, delta: float) -> tuple[float, np.ndarray]:
    begin = time.perf_counter()
    critic = Critic(data[0]["features"].shape[1], gamma=gamma, lam=lam, delta=delta)
    for tr in data:
        critic.add(tr["features"], tr["rewards"], rho=tr["rho"], end="truncated")
    w = critic.solve().w
    return time.perf_counter() - begin, w


def stacked(data: list[dict]) -> dict:
    """The samples of all trajectories stacked, as a vectorised numpy user holds them."""
    return {
        "now": np.concatenate([tr["features"][:-1] for tr in data]),
        "next": np.concatenate([tr["features"][1:] for tr in data]),
        "rho_next": np.concatenate([tr["rho"][1:] for tr in data]),
        "rewards": np.concatenate([tr["rewards"] for tr in data]),
    }


def numpy_lstdq0_seconds(s: dict, gamma: float, delta: float) -> tuple[float, np.ndarray]:
    """LSTDQ(0) vectorised in numpy on the stacked samples:
    A = Phi' (Phi - gamma diag(rho') Phi'), b = Phi' r, w = (A + delta I)^-1 b."""
    begin = time.perf_counter()
    now = s["now"]
    a = now.T @ (now - gamma * s["rho_next"][:, None] * s["next"])
    b = now.T @ s["rewards"]
    w = np.linalg.solve(a + delta * np.eye(a.shape[0]), b)
    return time.perf_counter() - begin, w


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", default="target/python-speed.json")
    parser.add_argument("--steps", type=int, default=60_000, help="steps of the single environment per round")
    parser.add_argument("--num-envs", type=int, default=32)
    parser.add_argument("--vector-steps", type=int, default=5_000, help="vector steps per round")
    parser.add_argument("--repeats", type=int, default=5)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--quick", action="store_true", help="a tenth of the steps, 2 rounds")
    args = parser.parse_args()
    if args.quick:
        args.steps //= 10
        args.vector_steps //= 10
        args.repeats = 2

    record = {"settings": settings(args), "rounds": []}
    data = critic_data(64, 50, 3000, args.seed)
    data_stacked = stacked(data)
    bare = gym.make(ENV_ID).unwrapped
    wrapped = gym.make(ENV_ID)
    for r in range(args.repeats):
        row = {
            "rust_env_s": _native.rust_step_seconds("first_straight", args.seed, args.steps, ACTIONS),
            "python_bare_env_s": python_env_seconds(bare, args.steps, args.seed),
            "python_gymnasium_make_env_s": python_env_seconds(wrapped, args.steps, args.seed),
        }
        for threads, name in ((1, "1_thread"), (2, "2_threads")):
            share = vector_seconds(args.num_envs, threads, args.vector_steps, args.seed)
            row[f"vector_{name}_s"] = share.elapsed
            row[f"vector_{name}_cpus"] = share.cpus
            row[f"vector_{name}_other_cpus"] = share.other_cpus
            share = rust_vector_seconds(args.num_envs, threads, args.vector_steps, args.seed)
            row[f"rust_vector_{name}_s"] = share.steps_s
            row[f"rust_vector_{name}_cpus"] = share.cpus
            row[f"rust_vector_{name}_other_cpus"] = share.other_cpus
        row["offnac_critic_s"], _ = offnac_critic_seconds(data, 0.99, 0.9, 1e-6)
        row["numpy_lstdq0_s"], _ = numpy_lstdq0_seconds(data_stacked, 0.99, 1e-6)
        record["rounds"].append(row)
        print(f"round {r + 1}/{args.repeats}: " + ", ".join(f"{k} {v}" if v is None else f"{k} {v:.4f}" for k, v in row.items()), flush=True)

    best_round = {k: min(record["rounds"], key=lambda row: row[k]) for k in record["rounds"][0] if k.endswith("_s")}
    best = {k: row[k] for k, row in best_round.items()}
    env_steps_vector = args.num_envs * args.vector_steps
    rates = {
        "rust_env_steps_per_s": args.steps / best["rust_env_s"],
        "python_bare_env_steps_per_s": args.steps / best["python_bare_env_s"],
        "python_gymnasium_make_env_steps_per_s": args.steps / best["python_gymnasium_make_env_s"],
        "vector_1_thread_env_steps_per_s": env_steps_vector / best["vector_1_thread_s"],
        "vector_2_threads_env_steps_per_s": env_steps_vector / best["vector_2_threads_s"],
        "rust_vector_1_thread_env_steps_per_s": env_steps_vector / best["rust_vector_1_thread_s"],
        "rust_vector_2_threads_env_steps_per_s": env_steps_vector / best["rust_vector_2_threads_s"],
        "offnac_critic_ms": 1e3 * best["offnac_critic_s"],
        "numpy_lstdq0_ms": 1e3 * best["numpy_lstdq0_s"],
    }
    # The CPU shares of the round each best vector figure comes from.
    cpu_shares = {
        f"{k[:-2]}_{what}": best_round[k][f"{k[:-2]}_{what}"]
        for k in best_round
        if "vector" in k
        for what in ("cpus", "other_cpus")
    }
    ratios = {
        "binding_overhead_bare": rates["rust_env_steps_per_s"] / rates["python_bare_env_steps_per_s"],
        "binding_overhead_gymnasium_make": rates["rust_env_steps_per_s"] / rates["python_gymnasium_make_env_steps_per_s"],
        "vector_2_threads_over_single_bare": rates["vector_2_threads_env_steps_per_s"] / rates["python_bare_env_steps_per_s"],
        "vector_2_threads_over_single_gymnasium_make": rates["vector_2_threads_env_steps_per_s"] / rates["python_gymnasium_make_env_steps_per_s"],
        "vector_2_threads_over_1_thread": rates["vector_2_threads_env_steps_per_s"] / rates["vector_1_thread_env_steps_per_s"],
        "rust_vector_2_threads_over_1_thread": rates["rust_vector_2_threads_env_steps_per_s"] / rates["rust_vector_1_thread_env_steps_per_s"],
        "vector_1_thread_over_rust_vector_1_thread": rates["vector_1_thread_env_steps_per_s"] / rates["rust_vector_1_thread_env_steps_per_s"],
        "numpy_lstdq0_over_offnac_critic": rates["numpy_lstdq0_ms"] / rates["offnac_critic_ms"],
    }
    record["best"] = rates
    record["best_cpu_shares"] = cpu_shares
    record["ratios"] = ratios
    record["settings"]["load_average_at_end"] = os.getloadavg()
    out = Path(args.out)
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text(json.dumps(record, indent=2, default=str) + "\n")
    for k, v in {**rates, **cpu_shares, **ratios}.items():
        print(f"{k:45s} {'-':>12s}" if v is None else f"{k:45s} {v:12.2f}")
    print(f"written to {out}")


if __name__ == "__main__":
    main()
