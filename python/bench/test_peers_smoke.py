"""Smoke tests of the peer runners (python/bench/peers.py), in the benchmark's own environment:

    target/bench-venv/bin/python -m pytest -q python/bench/test_peers_smoke.py

Not part of the project's test command (its venv has neither MushroomRL nor SB3). Short runs.
"""

from __future__ import annotations

import os
import sys

import gymnasium as gym
import numpy as np
import pytest

sys.path.insert(0, os.path.dirname(__file__))

import peers  # noqa: E402

# Elsewhere (the project's own venv) these tests are skipped, not failed.
pytest.importorskip("mushroom_rl")
pytest.importorskip("stable_baselines3")

ROW_KEYS = {"task", "method", "library", "seed", "steps_to_threshold", "reached", "final_return", "seconds",
            "env_steps", "curve"}


def test_placeholder_features_scale_to_unit_box():
    f = peers.placeholder_features("CartPole-v1")
    assert np.allclose(f(np.array([2.4, -3.0, 0.0, 3.5])), [1.0, 1.0, -1.0, 0.0, 1.0])
    for task in ("Acrobot-v1", "MountainCar-v0", "Pendulum-v1", "MountainCarContinuous-v0"):
        space = gym.make(task).observation_space
        f = peers.placeholder_features(task)
        assert np.allclose(f(space.low), np.r_[1.0, -np.ones(space.shape[0])])
        assert np.allclose(f(space.high), np.r_[1.0, np.ones(space.shape[0])])
        assert f(space.low).dtype == np.float64


def test_evaluation_points_and_evaluate_is_deterministic():
    assert peers.evaluation_points(10, 5) == [5, 10]
    assert peers.evaluation_points(12, 5) == [5, 10, 12]
    env = gym.make("CartPole-v1")
    a = peers.evaluate(env, lambda obs: int(obs[2] + obs[3] > 0))
    b = peers.evaluate(env, lambda obs: int(obs[2] + obs[3] > 0))
    assert a == b and a > 100


def test_softmax_diff_log_matches_finite_differences():
    rng = np.random.default_rng(0)
    pol = peers.LinearSoftmaxPolicy(4, 3)
    w = rng.normal(size=12)
    pol.set_weights(w)
    s = rng.normal(size=4)
    for a in range(3):
        g = pol.diff_log(s, np.array([a]))
        num = np.zeros_like(w)
        for k in range(w.size):
            e = np.zeros_like(w)
            e[k] = 1e-6
            pol.set_weights(w + e)
            hi = np.log(pol(s, np.array([a])))
            pol.set_weights(w - e)
            lo = np.log(pol(s, np.array([a])))
            num[k] = (hi - lo) / 2e-6
        pol.set_weights(w)
        assert np.allclose(g, num, atol=1e-6)
    assert np.isclose(pol(s).sum(), 1.0)


def test_gpomdp_padded_equals_library_on_equal_length_episodes():
    from mushroom_rl.algorithms.policy_search import GPOMDP

    mdp = peers.GymnasiumMDP(gym.make("Pendulum-v1"), peers.placeholder_features("Pendulum-v1"), 0.99, 0)
    rng = np.random.default_rng(1)
    grads = []
    for cls in (GPOMDP, peers.GPOMDPPadded):
        pol = peers.LinearSoftmaxPolicy(4, 2)
        pol.set_weights(np.linspace(-1, 1, 8))
        agent = cls(mdp.info, pol, peers.make_optimizer("sgd", 1.0))
        rng = np.random.default_rng(1)
        dataset = []
        for _ in range(3):  # three episodes of 5 steps, random rewards
            for t in range(5):
                dataset.append((rng.normal(size=4), np.array([rng.integers(2)]), float(rng.normal()), None, False,
                                t == 4))
        agent.fit(dataset)
        grads.append(pol.get_weights() - np.linspace(-1, 1, 8))
    assert np.allclose(grads[0], grads[1])
    assert np.linalg.norm(grads[0]) > 0


@pytest.mark.parametrize("method", ["reinforce", "gpomdp", "gpomdp-padded", "enac"])
def test_mushroom_run_counts_steps_and_evaluates(method):
    row = peers.run("CartPole-v1", method, seed=3, steps=2500, eval_every=1000, episodes_per_fit=4)
    assert ROW_KEYS <= row.keys()
    assert row["env_steps"] == 2500
    assert [s for s, _ in row["curve"]] == [1000, 2000, 2500]
    assert row["final_return"] == row["curve"][-1][1]
    assert row["seconds"] > 0 and row["library"] == "mushroom_rl"


def test_mushroom_is_reproducible_and_continuous_works():
    a = peers.run("Pendulum-v1", "enac", seed=1, steps=1200, eval_every=600, episodes_per_fit=2)
    b = peers.run("Pendulum-v1", "enac", seed=1, steps=1200, eval_every=600, episodes_per_fit=2)
    assert a["curve"] == b["curve"]
    assert a["settings"]["policy"] == "DiagonalGaussianPolicy"


def test_ppo_run_stops_at_exact_steps():
    row = peers.run("CartPole-v1", "ppo", seed=0, steps=300, eval_every=100)
    assert ROW_KEYS <= row.keys()
    assert row["env_steps"] == 300
    assert [s for s, _ in row["curve"]] == [100, 200, 300]
    assert [s for s, _ in row["rolling_training_return"]] == [100, 200, 300]
    assert row["steps_to_rolling_threshold"] is None


def test_feature_specs():
    obs = np.array([3.0, -1.0, 0.1, 9.0])  # outside the box in x and angle_dot: clipped
    placeholder = peers.features_from_spec("CartPole-v1", "placeholder")(obs)
    assert np.allclose(placeholder, [1.0, 1.0, -1.0 / 3.0, 0.1 / 0.21, 1.0])
    try:
        import offnac.features  # noqa: F401
    except ImportError:
        with pytest.raises(RuntimeError, match="--with-offnac"):
            peers.features_from_spec("CartPole-v1", "linear")
        pytest.skip("offnac is not installed here (scripts/bench-peers-env.sh --with-offnac)")
    # The project's linear map over the same box is the placeholder.
    assert np.allclose(peers.features_from_spec("CartPole-v1", "linear")(obs), placeholder)
    fourier = peers.features_from_spec("MountainCar-v0", {"name": "fourier", "order": 3})
    assert fourier(np.array([-0.5, 0.01])).shape == (16,)
    row = peers.run("MountainCar-v0", "enac", seed=0, steps=600, eval_every=600, episodes_per_fit=2,
                    features={"name": "fourier", "order": 3})
    assert row["settings"]["n_features"] == 16 and row["env_steps"] == 600
