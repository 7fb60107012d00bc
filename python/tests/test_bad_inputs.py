"""Bad arguments at the Python edges: each raises the right exception, naming the argument
and the value, before anything native is made or moved.

The cases are those counted in docs/reliability.md (the Python section).
"""

import copy
import functools
import pickle
import subprocess
import sys
from pathlib import Path

import gymnasium as gym
import numpy as np
import pytest

import offnac
from offnac.critics import Critic, RecursiveCritic

# Values that are not integers, with the name the message must show.
NOT_INTEGERS = [2.5, 2.0, "2", True, np.bool_(True), None, [2], np.float64(2.0)]
NEGATIVE = [-1, -2, -(2**70), np.int64(-3)]


def _vector(**kwargs):
    return offnac.CrankCourseVectorEnv(**{"num_envs": 2, **kwargs})


@pytest.mark.parametrize("name", ["num_envs", "num_threads", "width", "height"])
@pytest.mark.parametrize("value", NOT_INTEGERS + NEGATIVE + [0, 2**64])
def test_vector_sizes_must_be_integers_in_range(name, value):
    with pytest.raises(ValueError, match=rf"^{name} must be .*got "):
        _vector(**{name: value})


@pytest.mark.parametrize("value", NOT_INTEGERS[:-3] + [-2, -(2**70), 0, 2**64, np.float64(3.0)])
def test_vector_max_episode_steps_must_be_a_positive_integer(value):
    with pytest.raises(ValueError, match=r"^max_episode_steps must be .*got "):
        _vector(max_episode_steps=value)


def test_vector_accepts_numpy_integers_and_the_no_limit_conventions():
    env = _vector(num_envs=np.int64(3), num_threads=np.uint8(2), max_episode_steps=np.int32(7))
    assert (env.num_envs, env.num_threads, env.max_episode_steps) == (3, 2, 7)
    assert type(env.num_envs) is int and type(env.max_episode_steps) is int
    assert _vector(max_episode_steps=-1).max_episode_steps is None
    assert _vector(max_episode_steps=np.int64(-1)).max_episode_steps is None
    assert _vector(max_episode_steps=None).max_episode_steps is None


@pytest.mark.parametrize("make", [offnac.CrankCourseEnv, _vector], ids=["single", "vector"])
def test_start_and_pass_reward_are_checked(make):
    for start in ["nowhere", 1, None, b"first_straight"]:
        with pytest.raises(ValueError, match=r"^start must be one of .*got "):
            make(start=start)
    for reward in ["1", True, None, float("nan"), float("inf"), [1.0]]:
        with pytest.raises(ValueError, match=r"^pass_reward must be "):
            make(pass_reward=reward)
    assert make(pass_reward=np.float32(0.5)).pass_reward == 0.5


@pytest.mark.parametrize("name", ["width", "height"])
@pytest.mark.parametrize("value", NOT_INTEGERS + [-1, 0, 15, 4097])
def test_single_render_sizes_are_checked_at_construction(name, value):
    with pytest.raises(ValueError, match=rf"^{name} must be .*got "):
        offnac.CrankCourseEnv(render_mode="rgb_array", **{name: value})


def test_render_size_bounds_are_accepted():
    env = offnac.CrankCourseEnv(render_mode="rgb_array", width=np.int16(16), height=16)
    env.reset(seed=0)
    assert env.render().shape == (16, 16, 3)


def test_paper_experiment_must_be_a_name():
    for experiment in [1, None, "table3"]:
        with pytest.raises(ValueError, match="table1"):
            offnac.CrankCoursePaperEnv(experiment=experiment)


# Stepping before reset: the message names the Python method, not the Rust one.


def test_step_before_reset_says_call_reset():
    for env in [offnac.CrankCourseEnv(), _vector(), offnac.CrankCoursePaperEnv()]:
        action = np.zeros(2, dtype=np.int64) if isinstance(env, offnac.CrankCourseVectorEnv) else 0
        with pytest.raises(RuntimeError, match=r"call reset\(\) before step\(\)") as raised:
            env.step(action)
        assert "begin_episode" not in str(raised.value)
    with pytest.raises(RuntimeError, match=r"call reset\(\)"):
        offnac.CrankCourseEnv().paper_observation()
    with pytest.raises(RuntimeError, match=r"call reset\(\)"):
        offnac.CrankCoursePaperEnv().step_raw(0)


# Critic shapes: the array that is wrong, in rows x columns.


def _q(t=4, q=3):
    rng = np.random.default_rng(5)
    return rng.normal(size=(t + 1, q)), rng.normal(size=t)


@pytest.mark.parametrize("cls", [Critic, RecursiveCritic])
def test_critic_shape_errors_name_the_array(cls):
    critic = cls(3, gamma=0.9, lam=0.5, delta=0.1)
    phi, r = _q()
    cases = [
        # rewards of length T + 1: features then needs T + 2 rows.
        (dict(features=phi, rewards=np.ones(5)), r"features has shape 5 x 3, but rewards has T = 5 entries .* 6 rows"),
        (dict(features=phi[:4], rewards=r), r"features has shape 4 x 3, .* T \+ 1 \(phi_0 .. phi_T\) = 5 rows"),
        (dict(features=phi[:, :2], rewards=r), r"features has shape 5 x 2, but the critic's dimension q is 3"),
        (dict(features=phi, rewards=r, rho=np.ones(4)), r"rho has 4 entries, .* T \+ 1 \(rho_0 .. rho_T\) = 5 entries"),
        (dict(features=phi, rewards=r, rho=np.ones(6), end="terminal"), r"rho has 6 entries, .* T \+ 1 or T \(terminal\)"),
        (dict(features=phi, rewards=r, start_weights=np.ones(5)), r"start_weights has 5 entries, .* = 4 entries"),
        (dict(features=phi, rewards=r[:, None]), r"rewards must have 1 dimension\(s\), got shape \(4, 1\)"),
        (dict(features=phi[0], rewards=r), r"features must have 2 dimension\(s\), got shape \(3,\)"),
        (dict(features=phi, rewards=r, end="finished"), r'end must be "terminal" or "truncated"'),
        (dict(features=phi, rewards=r, end=None), r'end must be "terminal" or "truncated"'),
    ]
    for kwargs, pattern in cases:
        with pytest.raises(ValueError, match=pattern):
            critic.add(**kwargs)
    # A terminal trajectory may give rho of length T.
    critic.add(phi, r, rho=np.ones(4), end="terminal")


def test_advantage_shape_errors_name_the_array():
    rng = np.random.default_rng(6)
    psi, adv, r = rng.normal(size=(5, 2)), rng.normal(size=(4, 1)), rng.normal(size=4)
    critic = Critic(3, gamma=0.9, lam=0.5, delta=0.1)
    cases = [
        (dict(rewards=np.ones(5)), r"state_features has shape 5 x 2, but rewards has T = 5 entries"),
        (dict(state_features=psi[:4]), r"state_features has shape 4 x 2, .* = 5 rows"),
        (dict(advantage_features=adv[:3]), r"advantage_features has shape 3 x 1, .* T \(adv_0 .. adv_\{T-1\}\) = 4 rows"),
        (dict(advantage_features=np.ones((4, 2))), r"state_features has 2 columns \(p\) and advantage_features 2 \(m\), but p \+ m must be .* q = 3"),
        (dict(rho=np.ones(5)), r"rho has 5 entries, .* = 4 entries"),
        (dict(start_weights=np.ones(3)), r"start_weights has 3 entries, .* = 4 entries"),
    ]
    for kwargs, pattern in cases:
        args = {"state_features": psi, "advantage_features": adv, "rewards": r, **kwargs}
        with pytest.raises(ValueError, match=pattern):
            critic.add_advantage(args.pop("state_features"), args.pop("advantage_features"), args.pop("rewards"), **args)
    critic.add_advantage(psi, adv, r)


@pytest.mark.parametrize("cls", [Critic, RecursiveCritic])
def test_critic_constants_are_checked(cls):
    for dim in [2.5, "3", True, -1, 0, None]:
        with pytest.raises(ValueError, match=r"^dim .* must be"):
            cls(dim, gamma=0.9, lam=0.5, delta=0.1)
    for name in ["gamma", "lam", "delta"]:
        for value in ["0.5", True, None]:
            kwargs = {"gamma": 0.9, "lam": 0.5, "delta": 0.1, name: value}
            with pytest.raises(ValueError, match=rf"^{name} must be a real number"):
                cls(2, **kwargs)
    with pytest.raises(ValueError, match="restart"):
        cls(2, gamma=0.9, lam=0.5, delta=0.1, restart=1)
    assert cls(np.int64(2), gamma=np.float32(0.5), lam=1, delta=0.1).dim == 2


# Pickling and copying.


def _run(env, seed, steps, actions_seed=9):
    rng = np.random.default_rng(actions_seed)
    out = [env.reset(seed=seed)[0]]
    for _ in range(steps):
        obs, reward, terminated, truncated, info = env.step(int(rng.integers(2)))
        out.append((obs, reward, terminated, truncated, info["head"].copy(), info["passes"]))
        if terminated or truncated:
            out.append(env.reset()[0])
    return out


def _same(a, b):
    assert len(a) == len(b)
    for x, y in zip(a, b):
        if isinstance(x, tuple):
            assert np.array_equal(x[0], y[0]) and x[1:4] == y[1:4]
            assert np.array_equal(x[4], y[4]) and x[5] == y[5]
        else:
            assert np.array_equal(x, y)


@pytest.mark.parametrize("how", ["pickle", "deepcopy"])
def test_env_copies_before_and_between_episodes_behave_alike(how):
    clone = (lambda e: pickle.loads(pickle.dumps(e))) if how == "pickle" else copy.deepcopy
    env = offnac.CrankCourseEnv(start="two_sections", pass_reward=0.5)
    fresh = clone(env)
    assert (fresh.start, fresh.pass_reward) == ("two_sections", 0.5)
    _same(_run(env, 4, 300), _run(fresh, 4, 300))
    # Between episodes (the stream of np_random goes on alike).
    env.reset()
    other = clone(env)
    _same(_run(env, None, 200), _run(other, None, 200))


@pytest.mark.parametrize("how", ["pickle", "deepcopy"])
def test_env_copied_in_an_episode_goes_on_identically(how):
    clone = (lambda e: pickle.loads(pickle.dumps(e))) if how == "pickle" else copy.deepcopy
    env = gym.make("offnac:OffNac/CrankCourse-v0", max_episode_steps=500)
    env.reset(seed=11)
    for _ in range(150):
        env.step(1)
    other = clone(env)
    assert np.array_equal(other.unwrapped.paper_observation(), env.unwrapped.paper_observation())
    for _ in range(400):
        a = env.step(0)
        b = other.step(0)
        assert np.array_equal(a[0], b[0]) and a[1:4] == b[1:4]
        assert np.array_equal(a[4]["head"], b[4]["head"]) and a[4]["contacts"] == b[4]["contacts"]
        if a[2] or a[3]:
            break
    _same(_run(env, None, 50), _run(other, None, 50))


def test_terminated_env_copies_refuse_steps_alike():
    env = offnac.CrankCourseEnv()
    env.reset(seed=0)
    terminated = False
    while not terminated:
        terminated = env.step(0)[2]
    other = copy.deepcopy(env)
    with pytest.raises(RuntimeError, match="over"):
        other.step(0)


def test_paper_env_copies_before_its_first_reset_only():
    env = offnac.CrankCoursePaperEnv("table2")
    other = pickle.loads(pickle.dumps(env))
    a, b = env.reset(seed=3), other.reset(seed=3)
    assert np.array_equal(a[0], b[0])
    assert env.step_raw(1) == other.step_raw(1)
    with pytest.raises(TypeError, match="before its first reset"):
        pickle.dumps(env)


def test_vector_env_refuses_to_be_pickled_with_a_reason():
    with pytest.raises(TypeError, match="cannot be pickled"):
        pickle.dumps(_vector())


def test_async_vector_env_over_pickled_envs():
    # "spawn" pickles the environments themselves into the two worker processes.
    envs = [offnac.CrankCourseEnv(), offnac.CrankCourseEnv(start="two_sections")]
    vec = gym.vector.AsyncVectorEnv(
        [functools.partial(copy.deepcopy, e) for e in envs], context="spawn", autoreset_mode=gym.vector.AutoresetMode.DISABLED
    )
    try:
        obs, _ = vec.reset(seed=[7, 8])
        single = [e.reset(seed=s)[0] for e, s in zip(envs, [7, 8])]
        assert np.array_equal(obs, np.stack(single))
        for t in range(100):
            actions = np.array([t % 2, (t // 3) % 2])
            obs, rewards, terminated, truncated, _ = vec.step(actions)
            for i, e in enumerate(envs):
                o, r, term, trunc, _ = e.step(int(actions[i]))
                assert np.array_equal(obs[i], o) and rewards[i] == r and terminated[i] == term
            if terminated.any():
                break
    finally:
        vec.close()


# Running from inside python/: a clear message instead of a circular import.


def test_source_tree_import_explains_the_shadowing():
    source = Path(__file__).resolve().parents[1]
    if not (source / "offnac" / "__init__.py").exists() or any((source / "offnac").glob("_native*.so")):
        pytest.skip("no source tree without a compiled module beside the tests")
    done = subprocess.run(
        [sys.executable, "-c", "import offnac"], cwd=source, capture_output=True, text=True
    )
    assert done.returncode != 0
    assert "ImportError" in done.stderr and "shadows the installed package" in done.stderr
    assert "circular import" not in done.stderr.splitlines()[-1]
