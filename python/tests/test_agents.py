"""offnac.agents: off-NAC and on-NAC on Gymnasium environments, the Rust learner doing the work."""

from __future__ import annotations

import json
import os
import shutil
import subprocess
from pathlib import Path

import gymnasium as gym
import numpy as np
import pytest
from gymnasium import spaces

import offnac
from offnac.agents import FEATURES, OffNAC, OnNAC

ROOT = Path(__file__).resolve().parents[2]


def test_return(agent, env_id, seeds):
    """The mean return of the agent's most probable actions over one episode per seed."""
    env = gym.make(env_id)
    agent._native.freeze_normaliser(True)
    returns = []
    for seed in seeds:
        obs, _ = env.reset(seed=seed)
        total, done = 0.0, False
        while not done:
            action, _ = agent.predict(obs, deterministic=True)
            obs, reward, terminated, truncated, _ = env.step(action)
            total += reward
            done = terminated or truncated
        returns.append(total)
    agent._native.freeze_normaliser(False)
    return float(np.mean(returns))


test_return.__test__ = False


def test_off_nac_defaults_learn_cartpole():
    """OffNAC(env, seed=s).learn(100_000) at its defaults reaches a mean test return of at least
    195 over 10 episodes for at least 4 of the 5 seeds 101-105. The defaults were chosen on
    other seeds (the Rust example's 1-8); on seeds 1-10 every run passed (lowest 340), so a
    correct learner fails this with a small chance, and a broken one (no learning: about 9-40)
    cannot pass."""
    passed = []
    for seed in range(101, 106):
        agent = OffNAC(gym.make("CartPole-v1"), seed=seed).learn(100_000)
        assert agent.num_timesteps == 100_000
        passed.append(test_return(agent, "CartPole-v1", range(10_000, 10_010)) >= 195)
    assert sum(passed) >= 4, passed


def test_the_log_and_the_budget():
    agent = OffNAC(gym.make("CartPole-v1"), seed=3).learn(2_000)
    assert agent.num_timesteps == 2_000
    assert sum(r["steps"] for r in agent.log) == 2_000
    first = agent.log[0]
    for key in ("return", "steps", "eta_norm", "ess", "sigma", "step_length", "theta", "timesteps"):
        assert key in first
    assert first["sigma"] == 0.1
    assert all(1.0 <= r["ess"] <= 10.0 for r in agent.log if r["ess"] is not None)
    # A second learn() continues where the first stopped.
    agent.learn(500)
    assert agent.num_timesteps == 2_500
    # Same seed, same run.
    again = OffNAC(gym.make("CartPole-v1"), seed=3).learn(2_000)
    assert [r["theta"] for r in again.log] == [r["theta"] for r in agent.log[: len(again.log)]]


def test_callback_stops_and_log_saves(tmp_path):
    seen = []
    agent = OffNAC(gym.make("CartPole-v1"), seed=4)
    agent.learn(50_000, callback=lambda record: seen.append(record) or len(seen) < 3)
    assert len(seen) == 3 and len(agent.log) == 3
    agent.save_log(tmp_path / "log.csv")
    lines = (tmp_path / "log.csv").read_text().splitlines()
    assert len(lines) == 4 and lines[0].startswith("episode,")


def test_continuous_actions_on_pendulum_and_save_load(tmp_path):
    env = gym.make("Pendulum-v1")
    agent = OffNAC(env, seed=5, features={"name": "fourier", "order": 2}).learn(3_000)
    assert agent.num_timesteps == 3_000
    obs, _ = env.reset(seed=0)
    action, state = agent.predict(obs, deterministic=True)
    assert state is None
    assert action.shape == (1,) and -2.0 <= action[0] <= 2.0
    drawn = [agent.predict(obs)[0][0] for _ in range(50)]
    assert len(set(drawn)) > 1, "a draw is random"
    assert all(-2.0 <= a <= 2.0 for a in drawn), "draws are clipped to the box"
    agent.save(tmp_path / "agent.json")
    loaded = OffNAC.load(tmp_path / "agent.json", env=gym.make("Pendulum-v1"))
    np.testing.assert_array_equal(loaded.theta, agent.theta)
    agent._native.freeze_normaliser(True)
    np.testing.assert_array_equal(
        loaded.predict(obs, deterministic=True)[0], agent.predict(obs, deterministic=True)[0]
    )
    with pytest.raises(ValueError, match="spaces"):
        OffNAC.load(tmp_path / "agent.json", env=gym.make("CartPole-v1"))
    with pytest.raises(ValueError, match="not OnNAC|holds an off"):
        OnNAC.load(tmp_path / "agent.json")


@pytest.mark.parametrize(
    "features",
    [
        "linear",
        {"name": "fourier", "order": 2},
        {"name": "fourier", "order": 3, "coupled": False},
        {"name": "rbf", "per_dim": 3},
        {"name": "tiles", "tilings": 4, "tiles": 2},
    ],
)
def test_every_feature_map_and_on_nac_run(features):
    for cls in (OffNAC, OnNAC):
        agent = cls(gym.make("CartPole-v1"), seed=6, features=features).learn(1_000)
        assert agent.num_timesteps == 1_000
        assert np.isfinite(agent.theta).all()
    assert set(FEATURES) == {"linear", "fourier", "rbf", "tiles"}


class _Custom(gym.Env):
    """An environment whose observations can be made to disagree with its space."""

    def __init__(self, shape=(3,), bad=None):
        self.observation_space = spaces.Box(-1.0, 1.0, shape=shape, dtype=np.float64)
        self.action_space = spaces.Discrete(2)
        self.bad = bad

    def reset(self, *, seed=None, options=None):
        super().reset(seed=seed)
        return self._obs(), {}

    def step(self, action):
        return self._obs(), 1.0, False, False, {}

    def _obs(self):
        if self.bad == "shape":
            return np.zeros(5)
        if self.bad == "nan":
            return np.array([0.0, np.nan, 0.0])
        return np.zeros(3)


def test_bad_arguments_raise_value_errors_naming_them():
    cartpole = gym.make("CartPole-v1")
    with pytest.raises(ValueError, match="alpha"):
        OffNAC(cartpole, alpha=float("nan"))
    with pytest.raises(ValueError, match="alpha"):
        OffNAC(cartpole, alpha=-1.0)
    with pytest.raises(ValueError, match="gamma"):
        OffNAC(cartpole, gamma=2.0)
    with pytest.raises(ValueError, match="capacity"):
        OffNAC(cartpole, capacity=0)
    with pytest.raises(ValueError, match='unknown constant "alhpa"'):
        OffNAC(cartpole, alhpa=0.1)
    with pytest.raises(ValueError, match='unknown constant "sigma"'):
        OnNAC(cartpole, sigma=0.1)
    with pytest.raises(ValueError, match="features"):
        OffNAC(cartpole, features="wavelets")
    with pytest.raises(ValueError, match="features"):
        OffNAC(cartpole, features={"name": "fourier", "degree": 3})
    with pytest.raises(ValueError, match="order"):
        OffNAC(cartpole, features={"name": "fourier", "order": 40})
    with pytest.raises(ValueError, match="features: the map gives 4096 features"):
        OffNAC(gym.make("Acrobot-v1"), features={"name": "fourier", "order": 3})
    with pytest.raises(ValueError, match="seed"):
        OffNAC(cartpole, seed=-1)
    with pytest.raises(ValueError, match="normalise=False"):
        OffNAC(cartpole, normalise=False)
    with pytest.raises(ValueError, match="total_timesteps"):
        OffNAC(cartpole).learn(-5)
    with pytest.raises(ValueError, match="env: the observation space"):
        OffNAC(_Custom(shape=(2, 2)))
    multi = _Custom()
    multi.action_space = spaces.MultiDiscrete([2, 2])
    with pytest.raises(ValueError, match="env: the action space"):
        OffNAC(multi)
    with pytest.raises(ValueError, match="observation.*5 numbers.*3"):
        OffNAC(_Custom(bad="shape")).learn(10)
    with pytest.raises(ValueError, match="entry 1 is NaN"):
        OffNAC(_Custom(bad="nan")).learn(10)
    with pytest.raises(ValueError, match="observation"):
        OffNAC(cartpole).predict(np.zeros(7))


def test_an_environment_exception_reaches_the_caller_as_it_was():
    class Failing(_Custom):
        def step(self, action):
            raise KeyError("simulator blew up")

    with pytest.raises(KeyError, match="simulator blew up"):
        OffNAC(Failing()).learn(10)


def _reproduction(tmp_path, episodes):
    """Table 1's off-NAC run 0 as `cargo xtask reproduce` computes it."""
    xtask = ROOT / "target" / "release" / "xtask"
    command = [str(xtask)] if xtask.exists() else ["cargo", "run", "--release", "-q", "-p", "xtask", "--"]
    subprocess.run(
        command
        + ["reproduce", "table1", "--runs", "1", "--episodes", str(episodes), "--out", str(tmp_path), "--jobs", "1"],
        check=True,
        cwd=ROOT,
        capture_output=True,
    )
    return json.loads((tmp_path / "table1" / "off-nac" / "run-000.json").read_text())


def test_the_python_driven_table1_run_equals_the_reproduction(tmp_path):
    """The same learner from both languages: Python steps OffNac/CrankCoursePaper-v0 (one
    3000-step episode of the paper at a time, continued where the last stopped), Rust learns,
    and theta after every episode is the reproduction's to the bit."""
    episodes = 6
    run = _reproduction(tmp_path, episodes)
    agent = OffNAC.paper("off-nac", seed=run["seed"]).learn_episodes(episodes)
    assert [r["steps"] for r in agent.log] == [e["steps"] for e in run["episodes"]]
    assert [r["started_fresh"] for r in agent.log] == [e["started_fresh"] for e in run["episodes"]]
    for ours, theirs in zip(agent.log, run["episodes"]):
        assert ours["theta"] == theirs["theta"]
    assert agent.log[-1]["theta"] != run["theta0"], "theta moved: the comparison is not vacuous"


def test_the_paper_protocol_continues_episodes():
    env = gym.make("offnac:OffNac/CrankCoursePaper-v0")
    obs, info = env.reset(seed=3)
    assert info["continued"] is False and len(info["raw"]) == 3
    steps, truncated, terminated = 0, False, False
    while not (truncated or terminated):
        obs, reward, terminated, truncated, info = env.step(0)
        steps += 1
    if truncated:
        assert steps == 3000
        can = env.unwrapped.can_continue()
        obs, info = env.reset(options={"continue": True})
        assert info["continued"] is can
    with pytest.raises(ValueError, match="options"):
        env.reset(options={"resume": True})
    with pytest.raises(ValueError, match="action"):
        env.step(0.7)


def test_the_long_crank_course_gives_a_learning_signal():
    """OffNac/CrankCourseLong-v0 (20,000-step episodes, +1 per pass, -1 at a wall): the paper's
    theta_after scores above theta_before on average over the seeds 0-9 (one episode each), so
    that a standard agent at its defaults can tell them apart; on the default 3000-step id
    both score exactly 0."""
    def mean_return(theta):
        env = gym.make_vec("offnac:OffNac/CrankCourseLong-v0", num_envs=10)
        policy = offnac.FlatCpgPolicy(theta)
        rng = np.random.default_rng(0)
        obs, _ = env.reset(seed=0)
        totals = np.zeros(10)
        done = np.zeros(10, dtype=bool)
        while not done.all():
            obs, reward, terminated, truncated, _ = env.step(policy.sample(obs, rng))
            totals += np.where(done, 0.0, reward)
            done |= terminated | truncated
        env.close()
        return totals.mean()

    before, after = mean_return(offnac.THETA_BEFORE), mean_return(offnac.THETA_AFTER)
    assert before < after, (before, after)
