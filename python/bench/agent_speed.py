"""Speed of the Python agent, each figure beside a baseline measured in the same run.

    python python/bench/agent_speed.py [--out target/agent-speed.json] [--quick]

1. CartPole-v1: ``OffNAC`` learning at its defaults against the same environment (as
   ``gymnasium.make`` returns it) stepped bare from Python with random actions, both for the
   same number of steps: environment steps per second of each and their ratio (the target:
   the learner at most doubles a step's cost, a ratio of at least 0.5).
2. The crank course: the Python-driven Table 1 off-NAC run (``OffNAC.paper``, Python stepping
   ``OffNac/CrankCoursePaper-v0``) against the same run in Rust alone
   (``offnac._native.rust_paper_run_seconds``), the same seed and episodes (the target: within
   1.3x). The thetas of both are compared too.

Rounds are interleaved and every round is kept; the settings (versions, git revision,
machine, load) are written with the numbers. A benchmark script, not a test.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import subprocess
import time
from pathlib import Path

import gymnasium as gym
import numpy as np

import offnac
from offnac import _native
from offnac.agents import OffNAC


def bare_cartpole(steps: int, seed: int) -> float:
    env = gym.make("CartPole-v1")
    rng = np.random.default_rng(seed)
    actions = rng.integers(2, size=steps)
    env.reset(seed=seed)
    clock = time.perf_counter()
    for a in actions:
        _, _, terminated, truncated, _ = env.step(int(a))
        if terminated or truncated:
            env.reset()
    return time.perf_counter() - clock


def learning_cartpole(steps: int, seed: int) -> float:
    env = gym.make("CartPole-v1")
    clock = time.perf_counter()
    OffNAC(env, seed=seed).learn(steps)
    return time.perf_counter() - clock


def python_crank(seed: int, episodes: int) -> tuple[float, list[list[float]]]:
    clock = time.perf_counter()
    agent = OffNAC.paper("off-nac", seed=seed).learn_episodes(episodes)
    return time.perf_counter() - clock, [r["theta"] for r in agent.log]


def revision() -> str:
    try:
        out = subprocess.run(["git", "rev-parse", "HEAD"], capture_output=True, text=True, check=True)
        dirty = subprocess.run(["git", "status", "--porcelain"], capture_output=True, text=True).stdout.strip()
        return out.stdout.strip() + ("-dirty" if dirty else "")
    except (OSError, subprocess.CalledProcessError):
        return "unknown"


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--out", default="target/agent-speed.json")
    parser.add_argument("--quick", action="store_true", help="fewer steps and rounds")
    parser.add_argument("--repeats", type=int, default=3)
    args = parser.parse_args()
    steps = 20_000 if args.quick else 100_000
    episodes = 3 if args.quick else 30
    repeats = 1 if args.quick else args.repeats
    seed = 1

    rounds = []
    for r in range(repeats):
        bare = bare_cartpole(steps, seed + r)
        learn = learning_cartpole(steps, seed + r)
        rust, rust_thetas = _native.rust_paper_run_seconds("off-nac", seed, episodes)
        python, python_thetas = python_crank(seed, episodes)
        rounds.append(
            {
                "cartpole_bare_seconds": bare,
                "cartpole_learning_seconds": learn,
                "crank_rust_seconds": rust,
                "crank_python_seconds": python,
                "crank_same_thetas": rust_thetas == python_thetas,
            }
        )
        print(
            f"round {r}: CartPole bare {steps / bare:,.0f} steps/s, learning {steps / learn:,.0f} steps/s "
            f"(ratio {bare / learn:.2f}); crank Python {python:.2f} s against Rust {rust:.2f} s "
            f"({python / rust:.2f}x), same thetas {rust_thetas == python_thetas}",
            flush=True,
        )
    best = {
        "cartpole_ratio": max(r["cartpole_bare_seconds"] / r["cartpole_learning_seconds"] for r in rounds),
        "crank_python_over_rust": min(r["crank_python_seconds"] / r["crank_rust_seconds"] for r in rounds),
    }
    result = {
        "settings": {
            "steps": steps,
            "episodes": episodes,
            "repeats": repeats,
            "seed": seed,
            "offnac": offnac.__version__,
            "gymnasium": gym.__version__,
            "numpy": np.__version__,
            "python": platform.python_version(),
            "machine": platform.machine(),
            "cpus": os.cpu_count(),
            "load": os.getloadavg(),
            "revision": revision(),
        },
        "rounds": rounds,
        "best": best,
    }
    Path(args.out).parent.mkdir(parents=True, exist_ok=True)
    Path(args.out).write_text(json.dumps(result, indent=2))
    print(json.dumps(best))


if __name__ == "__main__":
    main()
