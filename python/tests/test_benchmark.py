"""The benchmark command's smoke test (one task, two methods, two seeds, 500 steps) and the
baselines and feature maps it relies on."""

from __future__ import annotations

import csv
import os
import shutil
import subprocess
from pathlib import Path

import gymnasium as gym
import numpy as np
import pytest

from offnac.agents import ENAC, GPOMDP, Reinforce
from offnac.features import FeatureMap

ROOT = Path(__file__).resolve().parents[2]


@pytest.mark.skipif(shutil.which("cargo") is None, reason="needs cargo for cargo xtask")
def test_the_benchmark_command_writes_paired_per_run_tables_and_resumes(tmp_path: Path) -> None:
    out = tmp_path / "bench"
    env = dict(os.environ, OFFNAC_PYTHON_ENV_READY="1")
    cmd = ["cargo", "xtask", "benchmark", "--smoke", "--out", str(out)]
    first = subprocess.run(cmd, cwd=ROOT, env=env, capture_output=True, text=True)
    assert first.returncode == 0, first.stderr[-2000:]
    with open(out / "CartPole-v1-runs.csv") as f:
        rows = list(csv.DictReader(f))
    assert sorted({r["method"] for r in rows}) == ["off-nac", "reinforce"]
    assert len(rows) == 4
    assert all(r["env_steps"] == "500" and r["budget"] == "500" for r in rows)
    seeds = {m: sorted(r["seed"] for r in rows if r["method"] == m) for m in ("off-nac", "reinforce")}
    assert seeds["off-nac"] == seeds["reinforce"], "runs must pair by seed"
    assert (out / "summary.md").read_text().count("| off-nac |") == 1
    # A second call finds every run done and computes the same tables.
    second = subprocess.run(cmd, cwd=ROOT, env=env, capture_output=True, text=True)
    assert second.returncode == 0, second.stderr[-2000:]
    assert "4 runs in this share, 4 already done" in second.stdout
    with open(out / "CartPole-v1-runs.csv") as f:
        assert list(csv.DictReader(f)) == rows


@pytest.mark.parametrize("cls", [Reinforce, GPOMDP, ENAC])
def test_each_baseline_learns_cartpole_beyond_a_random_policy(cls) -> None:
    # A random policy's mean return is about 22. After 30,000 steps at N = 10 and a Fisher
    # step of 0.3, the median over seeds 1-6 of the last 20 episodes' mean return must exceed
    # 60 (measured: REINFORCE 250-345 on every seed, GPOMDP 314-366, eNAC 22-497 with median
    # 98). The time-dependent baseline summed over surviving episodes only (a biased form)
    # gave GPOMDP a median of 9.3: this test fails for it.
    finals = []
    for seed in range(1, 7):
        agent = cls(gym.make("CartPole-v1"), seed=seed, alpha=0.3).learn(30_000)
        assert agent.num_timesteps == 30_000
        finals.append(float(np.mean(agent.episode_returns()[-20:])))
    assert np.median(finals) > 60, (cls.__name__, finals)


def test_a_baseline_refuses_bad_constants_and_names_them() -> None:
    env = gym.make("CartPole-v1")
    with pytest.raises(ValueError, match="episodes"):
        Reinforce(env, episodes_per_update=0)
    with pytest.raises(ValueError, match="ridge"):
        ENAC(env, ridge=-1.0)
    with pytest.raises(ValueError, match="capacity"):
        GPOMDP(env, capacity=10)
    with pytest.raises(ValueError, match="baseline"):
        Reinforce(env, baseline=3)


def test_a_baseline_is_deterministic_for_a_seed() -> None:
    a = ENAC(gym.make("CartPole-v1"), seed=5).learn(3_000).theta
    b = ENAC(gym.make("CartPole-v1"), seed=5).learn(3_000).theta
    assert a.tobytes() == b.tobytes()


def test_the_feature_map_is_the_agents_own() -> None:
    # The linear map: a bias and 2u - 1 with u the observation scaled to the box.
    phi = FeatureMap("linear", low=[-2.0, 0.0], high=[2.0, 10.0])
    assert phi.dim == 3 and phi.input_dim == 2
    np.testing.assert_allclose(phi(np.array([1.0, 2.5])), [1.0, 0.5, -0.5])
    batch = phi(np.array([[1.0, 2.5], [-2.0, 10.0]]))
    np.testing.assert_allclose(batch, [[1.0, 0.5, -0.5], [1.0, -1.0, 1.0]])
    assert FeatureMap({"name": "fourier", "order": 2}, [0, 0], [1, 1]).dim == 9
    with pytest.raises(ValueError):
        phi(np.array([1.0]))
    with pytest.raises(ValueError):
        FeatureMap("linear", low=[0.0], high=[0.0])
    # An agent with normalise=False over the observation space sees the same features: its
    # greedy action is the argmax of theta_a' phi(obs) over the actions, the last one's logit
    # being 0 (the softmax's reference), with phi this map over the same box.
    env = gym.make("MountainCar-v0")
    space = env.observation_space
    phi = FeatureMap("fourier", low=space.low, high=space.high)
    agent = Reinforce(env, features="fourier", normalise=False, seed=0)
    rng = np.random.default_rng(4)
    theta = rng.normal(size=2 * phi.dim)
    agent._native.set_theta(theta.tolist())
    for _ in range(50):
        obs = rng.uniform(space.low, space.high)
        logits = np.append(theta.reshape(2, phi.dim) @ phi(obs), 0.0)
        assert agent.predict(obs, deterministic=True)[0] == int(np.argmax(logits))


def _bench_module():
    import importlib
    import sys

    sys.path.insert(0, str(ROOT / "python" / "bench"))
    return importlib.import_module("benchmark")


def test_the_documented_tasks_and_grids_are_the_codes() -> None:
    # docs/benchmarks.md's task table and grid lines (the protocol refers to them) must say
    # what benchmark.py runs: thresholds, budgets, evaluation periods and every grid value.
    bench = _bench_module()
    text = (ROOT / "docs" / "benchmarks.md").read_text()
    names = {"the crank course": "CrankCourse"}
    rows = {}
    for line in text.splitlines():
        cells = [c.strip() for c in line.strip().strip("|").split("|")]
        if len(cells) == 5 and (cells[0] in bench.TASKS or cells[0] in names):
            rows[names.get(cells[0], cells[0])] = cells
    assert set(rows) == set(bench.TASKS)
    for name, (_, threshold, budget, period, _) in rows.items():
        task = bench.TASKS[name]
        if task.paper_episodes:
            assert budget == f"{task.paper_episodes} learning episodes"
            continue
        assert float(threshold) == task.threshold, name
        assert int(budget.replace(",", "")) == task.steps, name
        assert int(period.replace(",", "")) == task.eval_every, name
    alphas = sorted({c["alpha"] for c in bench.GRIDS["off-nac"]})
    assert "alpha {" + ", ".join(f"{a:g}" for a in alphas) + "}" in text
    for method in bench.OURS:
        assert bench.GRIDS[method] == bench.GRIDS["off-nac"], method
    sigmas = sorted({c["sigma0"] for c in bench.GRIDS["cma-es"]})
    assert "sigma0 {" + ", ".join(f"{s:g}" for s in sigmas) + "}" in text
    eps = sorted({c["alpha"] for c in bench.GRIDS["mushroom-enac"]})
    assert "eps {" + ", ".join(f"{e:g}" for e in eps) + "}" in text
    assert all(len(bench.GRIDS[m]) == 8 for m in bench.METHODS if m != "sb3-ppo")
