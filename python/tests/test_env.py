"""The Gymnasium environment: the checker, seeding, the episode rules, rendering, errors."""

import math
import warnings

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

import offnac

IDS = sorted(offnac.ENV_IDS)


def make(env_id="OffNac/CrankCourse-v0", **kwargs):
    return gym.make(f"offnac:{env_id}", **kwargs)


@pytest.mark.parametrize("env_id", IDS)
def test_check_env_passes_with_warnings_as_errors(env_id):
    env = make(env_id, render_mode="rgb_array")
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        # The checker asks for the bare environment (it warns about wrappers otherwise); it
        # makes the wrapped one itself, through the spec, for the render modes and close.
        check_env(env.unwrapped)
        # The wrapped environment, with Gymnasium's passive checker on its first calls.
        obs, info = env.reset(seed=3)
        for _ in range(5):
            obs, reward, terminated, truncated, info = env.step(env.action_space.sample())
        assert env.render().shape == (offnac.envs.RENDER_HEIGHT, offnac.envs.RENDER_WIDTH, 3)
    env.close()


def test_registered_ids_are_those_of_the_package():
    for env_id, start in offnac.ENV_IDS.items():
        spec = gym.spec(env_id)
        assert spec.max_episode_steps == 3000
        assert spec.kwargs == {"start": start}
        assert spec.vector_entry_point == "offnac.envs:CrankCourseVectorEnv"


def test_spaces():
    env = make()
    box = env.observation_space
    assert box.dtype == np.float32 and box.shape == (5,)
    assert np.all(np.isfinite(box.low)) and np.all(np.isfinite(box.high))
    assert env.action_space == gym.spaces.Discrete(2)


def rollout(env, seed, actions):
    obs, info = env.reset(seed=seed)
    trajectory = [(obs.copy(), info["head"].copy())]
    for a in actions:
        obs, reward, terminated, truncated, info = env.step(a)
        trajectory.append((obs.copy(), info["head"].copy(), reward, terminated, truncated))
        if terminated or truncated:
            break
    return trajectory


def exact_equal(t1, t2):
    return len(t1) == len(t2) and all(
        all(np.array_equal(np.asarray(x), np.asarray(y)) for x, y in zip(a, b))
        for a, b in zip(t1, t2)
    )


def test_same_seed_same_trajectory_and_other_seed_other_start():
    rng = np.random.default_rng(11)
    actions = (rng.random(600) < 0.05).astype(np.int64)
    t1 = rollout(make(), 5, actions)
    t2 = rollout(make(), 5, actions)
    assert len(t1) > 300  # a few hundred steps, ended by a wall contact or not
    assert exact_equal(t1, t2)
    t3 = rollout(make(), 6, actions)
    # The start head x is drawn from U[-0.4, 0.4]: another seed moves it.
    assert not np.array_equal(t1[0][1], t3[0][1])


def test_reset_without_seed_continues_the_generator():
    env = make()
    env.reset(seed=1)
    second = env.reset()[1]["head"]
    env2 = make()
    env2.reset(seed=1)
    assert np.array_equal(env2.reset()[1]["head"], second)


def test_start_states():
    env = make()
    for seed in range(5):
        obs, info = env.reset(seed=seed)
        x, y = info["head"]
        assert -0.4 <= x <= 0.4 and y == pytest.approx(-1.37)
        assert info["passes"] == 0 and info["contacts"] == 0
        # Lambda starts at 0 (cos = 1); the wall behind and to the side, not ahead.
        assert obs[0] == pytest.approx(1.0) and obs[1] == pytest.approx(0.0, abs=1e-6)
    sections = set()
    env = make("OffNac/CrankCourseTwoSections-v0")
    for seed in range(12):
        x, y = env.reset(seed=seed)[1]["head"]
        if y == pytest.approx(-1.13):
            assert -0.2 <= x <= 0.2
            sections.add("first")
        else:
            assert x == pytest.approx(4.12) and 2.8 <= y <= 3.2
            sections.add("horizontal")
    assert sections == {"first", "horizontal"}


def test_observation_encodes_the_paper_state():
    env = make()
    obs, _ = env.reset(seed=2)
    # Constant impulses curl the robot into a wall within several hundred steps; the state
    # where the episode ends (or step 700) is as good as any to compare with.
    for steps in range(1, 701):
        obs, _, terminated, truncated, _ = env.step(1)
        if terminated or truncated:
            break
    assert steps > 100
    lam, d, nu = env.unwrapped.paper_observation()
    expected = [math.cos(lam), math.sin(lam), d, math.cos(nu), math.sin(nu)]
    np.testing.assert_allclose(obs, expected, rtol=0, atol=1e-6)
    assert 0.0 <= lam < 2 * math.pi and 0.0 <= nu < 2 * math.pi
    assert 0.0 < d <= 1.07


def test_straight_run_is_truncated_by_the_time_limit_then_hits_the_wall():
    # omega0 alone runs straight up the first corridor into the first diagonal wall, about
    # 3,700-4,400 steps from the start (docs/simulator.md): the 3000-step limit comes first.
    env = make()
    env.reset(seed=0)
    for t in range(1, 3001):
        obs, reward, terminated, truncated, info = env.step(0)
        assert reward == 0.0 and not terminated
        assert truncated == (t == 3000)
    assert info["contacts"] == 0 and info["progress"] > 2.0
    # Without the limit the same run ends on the wall: reward -1, terminated, one contact.
    env = make(max_episode_steps=6000)
    env.reset(seed=0)
    for t in range(1, 6001):
        obs, reward, terminated, truncated, info = env.step(0)
        if terminated:
            break
        assert reward == 0.0
    assert terminated and not truncated and 3000 < t < 4500
    assert reward == -1.0 and info["contacts"] == 1 and info["passes"] == 0
    assert obs in env.observation_space


def test_render_draws_the_course_and_the_moving_body():
    env = make(render_mode="rgb_array", width=300, height=400)
    env.reset(seed=0)
    first = env.render()
    assert first.shape == (400, 300, 3) and first.dtype == np.uint8
    # White background, dark walls, the red head link somewhere.
    assert (first == 255).all(axis=2).mean() > 0.5
    assert (first < 60).all(axis=2).sum() > 500
    red = (first[..., 0] > 200) & (first[..., 1] < 80) & (first[..., 2] < 80)
    assert red.sum() > 0
    for _ in range(500):
        env.step(0)
    later = env.render()
    red_later = (later[..., 0] > 200) & (later[..., 1] < 80) & (later[..., 2] < 80)
    # The head moved up the corridor: its pixels moved up (smaller row index).
    assert np.argwhere(red_later)[:, 0].mean() < np.argwhere(red)[:, 0].mean() - 5
    env.close()


def test_render_without_mode_returns_none_and_warns():
    env = make().unwrapped
    env.reset(seed=0)
    with pytest.warns(UserWarning):
        assert env.render() is None


def test_bad_input_raises():
    with pytest.raises(ValueError, match="start distribution"):
        offnac.CrankCourseEnv(start="nowhere")
    with pytest.raises(ValueError, match="render_mode"):
        offnac.CrankCourseEnv(render_mode="human")
    with pytest.raises(ValueError, match="width"):
        offnac.CrankCourseEnv(render_mode="rgb_array", width=4)
    env = offnac.CrankCourseEnv(render_mode="rgb_array")
    env.reset(seed=0)
    with pytest.raises(ValueError, match="action"):
        env.step(2)
    with pytest.raises(ValueError, match="action"):
        env.step(-1)
    fresh = offnac.CrankCourseEnv()
    with pytest.raises(RuntimeError, match=r"call reset\(\) before step\(\)"):
        fresh.step(0)


def test_step_after_termination_raises():
    env = offnac.CrankCourseEnv()
    env.reset(seed=0)
    terminated = False
    while not terminated:
        _, _, terminated, _, _ = env.step(0)
    with pytest.raises(RuntimeError, match=r"over .*call reset\(\)"):
        env.step(0)
