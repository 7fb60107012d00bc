"""The paper's policies from Python: eq. 29-30 against the paper's formulas, and the two
published parameter vectors driving the robot through the Gymnasium API."""

import math
from pathlib import Path

import gymnasium as gym
import numpy as np
import pytest

import offnac

# Section 4.1: eight normalised Gaussians over (d, nu).
MU_D = np.array([0, 1, 0, 1, 0, 1, 0, 1], dtype=float)
MU_NU = np.array([0, 0, 2 / 3, 2 / 3, 2, 2, 4 / 3, 4 / 3]) * math.pi
SIGMA_D, SIGMA_NU = 0.3, 2 * math.pi / 3


def paper_impulse_probability(theta, lam, d, nu):
    """Eq. 29-30 as printed in section 4.1."""
    upsilon = np.exp(-((d - MU_D) ** 2) / (2 * SIGMA_D**2) - (nu - MU_NU) ** 2 / (2 * SIGMA_NU**2))
    psi = upsilon / upsilon.sum()
    psi0 = sum(theta[i] * (psi[i] - psi[i + 4]) for i in range(4))
    return 1.0 / (1.0 + math.exp(-psi0 * math.cos(lam - 1.5) + 10.0))


def encode(lam, d, nu):
    return np.array([math.cos(lam), math.sin(lam), d, math.cos(nu), math.sin(nu)], dtype=np.float32)


def test_flat_policy_is_eq_29_30():
    rng = np.random.default_rng(3)
    for theta in (offnac.THETA_BEFORE, offnac.THETA_AFTER, tuple(rng.normal(0, 20, 4))):
        policy = offnac.FlatCpgPolicy(theta)
        for _ in range(50):
            lam, d, nu = rng.uniform(0, 2 * math.pi), rng.uniform(0, 1.1), rng.uniform(0, 2 * math.pi)
            expected = paper_impulse_probability(theta, lam, d, nu)
            assert policy.impulse_probability_at(lam, d, nu) == pytest.approx(expected, rel=1e-12, abs=1e-300)
            # Through the float32 observation: Lambda and nu come back from cos and sin to
            # about 1e-7 rad, which moves p by a relative 1e-5 at most for these theta.
            p = policy.impulse_probability(encode(lam, d, nu))
            assert p == pytest.approx(expected, rel=1e-4, abs=1e-12)


def test_action_probabilities_and_sampling():
    policy = offnac.FlatCpgPolicy(offnac.THETA_AFTER)
    obs = np.stack([encode(1.5, 0.2, 5.5), encode(4.6, 0.2, 5.5), encode(1.5, 0.9, 3.0)])
    probs = policy(obs)
    assert probs.shape == (3, 2)
    np.testing.assert_allclose(probs.sum(axis=1), 1.0, rtol=0, atol=1e-15)
    np.testing.assert_allclose(policy(obs[0]), probs[0], rtol=0, atol=0)
    # Wall close on the right (nu near 2 pi - 0.8): theta_after fires at cos(Lambda - 1.5) > 0
    # (turning left) and not at the opposite phase.
    assert probs[0, 1] > 0.5 and probs[1, 1] < 1e-3
    a1 = policy.sample(obs, np.random.default_rng(5))
    a2 = policy.sample(obs, np.random.default_rng(5))
    assert a1.dtype == np.int64 and np.array_equal(a1, a2)
    u = np.random.default_rng(5).random(3)
    assert np.array_equal(a1, (u < probs[:, 1]).astype(np.int64))
    assert isinstance(policy.sample(obs[0], np.random.default_rng(0)), int)


def test_hierarchical_initial_tree_is_a_flat_32_leaf_policy():
    # Eq. 32: a leaf's coefficient is the product of the parameters on its path; with every
    # layer below the top at 1, the left half of the leaves gets top[0], the right half top[1].
    top = (-7.0, -3.0)
    theta = offnac.HierarchicalCpgPolicy.initial_theta(top)
    assert theta.shape == (62,)
    tree = offnac.HierarchicalCpgPolicy(theta)
    flat = offnac.FlatCpgPolicy([top[0]] * 16 + [top[1]] * 16, basis="thirty_two")
    rng = np.random.default_rng(1)
    obs = np.stack([encode(*x) for x in rng.uniform([0, 0, 0], [2 * math.pi, 1.1, 2 * math.pi], (40, 3))])
    np.testing.assert_allclose(tree.impulse_probability(obs), flat.impulse_probability(obs), rtol=1e-12, atol=1e-300)


def test_bad_policy_input_raises():
    with pytest.raises(ValueError, match="4 parameters"):
        offnac.FlatCpgPolicy([1.0, 2.0])
    with pytest.raises(ValueError, match="not finite"):
        offnac.FlatCpgPolicy([1.0, float("nan"), 0.0, 0.0])
    with pytest.raises(ValueError, match="basis"):
        offnac.FlatCpgPolicy(offnac.THETA_AFTER, basis="five")
    with pytest.raises(ValueError, match="62 parameters"):
        offnac.HierarchicalCpgPolicy(np.zeros(61))
    policy = offnac.FlatCpgPolicy()
    with pytest.raises(ValueError, match="5 entries"):
        policy(np.zeros(4))
    with pytest.raises(ValueError, match="non-finite"):
        policy(np.array([1.0, 0.0, np.inf, 1.0, 0.0]))
    with pytest.raises(ValueError, match="shape"):
        policy(np.zeros((2, 2, 5)))
    with pytest.raises(ValueError, match="real numbers"):
        policy(np.array(["a"] * 5))


def drive(theta, seed, max_steps=20_000):
    """theta through the Gymnasium API from a start state of seed `seed`, the coin flips from
    a generator of seed `seed + 1`, until the first pass, a wall contact or the step limit."""
    env = gym.make("offnac:OffNac/CrankCourse-v0", max_episode_steps=max_steps)
    policy = offnac.FlatCpgPolicy(theta)
    rng = np.random.default_rng(seed + 1)
    obs, info = env.reset(seed=seed)
    while True:
        obs, reward, terminated, truncated, info = env.step(policy.sample(obs, rng))
        if info["passes"] > 0 or terminated or truncated:
            return info["passes"] > 0, terminated


def test_theta_after_passes_and_theta_before_hits_the_wall():
    # The Rust calibration (docs/simulator.md, seeds 0-9, 20,000 steps): theta_after passes in
    # 9 of 10 rollouts, theta_before hits the first diagonal wall in all 10. Here the coin
    # flips come from numpy's generator instead of the Rust one, so single rollouts differ;
    # the figures asked for are at least 8 of 10 either way, for seeds 0-9.
    after = [drive(offnac.THETA_AFTER, seed) for seed in range(10)]
    before = [drive(offnac.THETA_BEFORE, seed) for seed in range(10)]
    assert sum(passed for passed, _ in after) >= 8, after
    assert sum(hit for _, hit in before) >= 8, before
    assert not any(passed for passed, _ in before), before


def test_readme_example_runs_and_passes(capsys):
    # The ten-line example of python/README.md, run as written (seed 1: a passing rollout).
    readme = (Path(__file__).resolve().parents[1] / "README.md").read_text()
    code = readme.split("```python\n", 1)[1].split("```", 1)[0]
    exec(compile(code, "README.md", "exec"), {})
    assert capsys.readouterr().out.startswith("passed the course")
