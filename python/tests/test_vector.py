"""The native vector form against N single environments stepped with the same seeds."""

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.vector import AutoresetMode

import offnac

ENV = "offnac:OffNac/CrankCourse-v0"


def single_envs_stepped(n, seed, actions, max_episode_steps):
    """N single environments with Gymnasium's next-step autoreset, done by hand."""
    envs = [gym.make(ENV, max_episode_steps=max_episode_steps) for _ in range(n)]
    obs = np.stack([env.reset(seed=seed + i)[0] for i, env in enumerate(envs)])
    done = np.zeros(n, dtype=bool)
    history = [(obs, None, None, None, None)]
    for a in actions:
        out = []
        for i, env in enumerate(envs):
            if done[i]:
                o, info = env.reset()
                out.append((o, 0.0, False, False, info))
            else:
                out.append(env.step(int(a[i])))
        obs = np.stack([o[0] for o in out])
        rewards = np.array([o[1] for o in out])
        terminated = np.array([o[2] for o in out])
        truncated = np.array([o[3] for o in out])
        heads = np.stack([o[4]["head"] for o in out])
        done = terminated | truncated
        history.append((obs, rewards, terminated, truncated, heads))
    return history


def vector_stepped(n, seed, actions, max_episode_steps, num_threads):
    env = gym.make_vec(ENV, num_envs=n, max_episode_steps=max_episode_steps, num_threads=num_threads)
    assert isinstance(env.unwrapped, offnac.CrankCourseVectorEnv)
    obs, info = env.reset(seed=seed)
    history = [(obs, None, None, None, None)]
    for a in actions:
        obs, rewards, terminated, truncated, info = env.step(a)
        assert info["_head"].all()
        history.append((obs, rewards, terminated, truncated, info["head"]))
    return history


def test_vector_equals_single_environments():
    # Three sub-environments, 4,600 steps with rare impulses and a 4,000-step limit: omega0
    # mostly runs into the first diagonal wall after 3,700-4,400 steps, so the run holds wall
    # contacts before the limit, truncations at it, and the autoresets after both.
    n, seed, steps, limit = 3, 20, 4600, 4000
    rng = np.random.default_rng(7)
    actions = (rng.random((steps, n)) < 0.002).astype(np.int64)
    expected = single_envs_stepped(n, seed, actions, limit)
    for threads in (1, 2):
        got = vector_stepped(n, seed, actions, limit, threads)
        assert len(got) == len(expected)
        for t, (g, e) in enumerate(zip(got, expected)):
            np.testing.assert_array_equal(g[0], e[0], err_msg=f"observations at step {t}")
            if t == 0:
                continue
            for k, name in enumerate(["rewards", "terminated", "truncated", "head"], start=1):
                np.testing.assert_array_equal(g[k], e[k], err_msg=f"{name} at step {t}")
    terminated = np.array([e[2] for e in expected[1:]])
    truncated = np.array([e[3] for e in expected[1:]])
    assert terminated.any() and truncated.any(), "the run must exercise both episode ends"


def test_vector_same_for_every_thread_count():
    # Five sub-environments cut into shares of 3 + 2 (2 threads), 2 + 2 + 1 (3 and 4 threads:
    # one pool thread without a share) and 1 each (8 threads: three without), with a 60-step
    # limit so that every share resets its sub-environments several times; every output must
    # equal the one-thread run (itself compared with single environments above) bit for bit.
    n, seed, steps, limit = 5, 3, 400, 60
    rng = np.random.default_rng(11)
    actions = (rng.random((steps, n)) < 0.05).astype(np.int64)

    def run(threads):
        env = gym.make_vec(ENV, num_envs=n, max_episode_steps=limit, num_threads=threads)
        out = [env.reset(seed=seed)]
        out += [env.step(a) for a in actions]
        env.close()
        return out

    expected = run(1)
    assert sum(int(o[3].sum()) for o in expected[1:]) >= 5 * (steps // (limit + 1))
    for threads in (2, 3, 4, 8):
        got = run(threads)
        for t, (g, e) in enumerate(zip(got, expected)):
            g_arrays = list(g[:-1]) + [g[-1][k] for k in sorted(g[-1])]
            e_arrays = list(e[:-1]) + [e[-1][k] for k in sorted(e[-1])]
            for g_array, e_array in zip(g_arrays, e_arrays, strict=True):
                np.testing.assert_array_equal(g_array, e_array, err_msg=f"{threads} threads, step {t}")


def test_vector_metadata_spaces_and_info():
    env = gym.make_vec(ENV, num_envs=4)
    assert env.metadata["autoreset_mode"] == AutoresetMode.NEXT_STEP
    assert env.unwrapped.max_episode_steps == 3000
    obs, info = env.reset(seed=0)
    assert obs.shape == (4, 5) and obs.dtype == np.float32
    assert obs in env.observation_space
    obs, rewards, terminated, truncated, info = env.step(np.zeros(4, dtype=np.int64))
    assert rewards.dtype == np.float64 and terminated.dtype == bool and truncated.dtype == bool
    assert info["head"].shape == (4, 2) and info["passes"].shape == (4,)
    assert set(info) == {"passes", "_passes", "contacts", "_contacts", "head", "_head", "progress", "_progress"}
    env.close()


def test_vector_render_and_errors():
    env = offnac.CrankCourseVectorEnv(num_envs=2, render_mode="rgb_array", width=90, height=120)
    with pytest.raises(RuntimeError, match="episode"):
        env.step(np.zeros(2, dtype=np.int64))
    env.reset(seed=0)
    frames = env.render()
    assert len(frames) == 2 and frames[0].shape == (120, 90, 3)
    with pytest.raises(ValueError, match="actions"):
        env.step(np.zeros(3, dtype=np.int64))
    with pytest.raises(ValueError, match="actions"):
        env.step(np.zeros(2, dtype=np.float64))
    with pytest.raises(ValueError, match="action"):
        env.step(np.array([0, 2]))
    with pytest.raises(ValueError, match="action"):
        env.step(np.array([0, -1]))
    with pytest.raises(ValueError, match="seeds"):
        env.reset(seed=[1, 2, 3])
    with pytest.raises(ValueError, match="num_envs"):
        offnac.CrankCourseVectorEnv(num_envs=0)
    assert gym.make_vec(ENV, num_envs=1, max_episode_steps=-1).unwrapped.max_episode_steps is None
    with pytest.raises(ValueError, match="max_episode_steps"):
        offnac.CrankCourseVectorEnv(num_envs=2, max_episode_steps=0)
    with pytest.raises(ValueError, match="num_threads"):
        offnac.CrankCourseVectorEnv(num_envs=2, num_threads=0)
