"""Wall-clock speed of off-NAC against MushroomRL's eNAC, side by side in one process.

    target/bench-venv/bin/python python/bench/speed_vs_peers.py [--steps 50000] [--rounds 3]
        [--tasks CartPole-v1 Pendulum-v1] [--out target/benchmark/speed.json]

It runs in the peers' environment (``scripts/bench-peers-env.sh --with-offnac``). Each task
is learned for the same number of steps with the same feature map (the benchmark's, from
``benchmark.TASKS``) by both methods, at their first grid candidates. Only the final
evaluation is made, and its time is excluded. The rounds are interleaved (off-NAC, eNAC,
off-NAC, ...), so that both see the same load, and every round is kept. The ratio is eNAC's
seconds over off-NAC's, round by round. The settings, the versions and the machine's load
are written with the numbers. This is a benchmark script, not a test.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import os
import platform
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
import benchmark  # noqa: E402
import peers  # noqa: E402


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--steps", type=int, default=50_000)
    parser.add_argument("--rounds", type=int, default=3)
    parser.add_argument("--tasks", nargs="+", default=["CartPole-v1", "Pendulum-v1"])
    parser.add_argument("--out", type=Path, default=Path("target/benchmark/speed.json"))
    args = parser.parse_args(argv)
    results = []
    for task_name in args.tasks:
        task = benchmark.TASKS[task_name]
        ours_settings = benchmark.GRIDS["off-nac"][0]
        peer_settings = benchmark.GRIDS["mushroom-enac"][0]
        for r in range(args.rounds):
            seed = benchmark.run_seed(1, task_name, r)
            ours = benchmark.run_ours(dataclasses.replace(task, eval_every=args.steps),
                                      "off-nac", seed, ours_settings, args.steps)
            peer = peers.run_mushroom(task_name, "enac", seed, args.steps, args.steps,
                                      features=task.features, optimizer=peer_settings["optimizer"],
                                      alpha=peer_settings["alpha"],
                                      episodes_per_fit=peer_settings["episodes_per_fit"])
            row = {
                "task": task_name, "round": r, "seed": seed, "steps": args.steps,
                "off_nac_seconds": ours["seconds"], "enac_seconds": peer["seconds"],
                "ratio": peer["seconds"] / ours["seconds"],
                "off_nac_final_return": ours["final_return"], "enac_final_return": peer["final_return"],
            }
            print(json.dumps(row), flush=True)
            results.append(row)
    record = {
        "revision": benchmark.revision(),
        "versions": peers.versions(),
        "machine": {"platform": platform.platform(), "cpus": os.cpu_count(), "load": os.getloadavg()},
        "settings": {"off-nac": benchmark.GRIDS["off-nac"][0], "mushroom-enac": benchmark.GRIDS["mushroom-enac"][0]},
        "rounds": results,
    }
    args.out.parent.mkdir(parents=True, exist_ok=True)
    args.out.write_text(json.dumps(record, indent=1))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
