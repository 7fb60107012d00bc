"""Peer implementations that the benchmark compares off-NAC with, under one protocol.

Runs in its own environment (``scripts/bench-peers-env.sh`` makes ``target/bench-venv``):

    target/bench-venv/bin/python python/bench/peers.py --task CartPole-v1 --method enac \\
        --seed 0 --steps 50000 --eval-every 5000 --alpha 0.01 --episodes-per-fit 10 --out run.json

Methods: ``reinforce``, ``gpomdp`` and ``enac`` from MushroomRL 1.10
(``mushroom_rl.algorithms.policy_search``) with a linear policy on a feature map, and ``ppo``
from Stable-Baselines3 at its defaults (``MlpPolicy`` on the raw observation).

The protocol (every method, here and in the benchmark of the project's own methods)
----------------------------------------------------------------------------------------
* Tasks and thresholds (:data:`TASKS`): ``CartPole-v1`` 475, ``Acrobot-v1`` -100,
  ``MountainCar-v0`` -110, ``Pendulum-v1`` -200, ``MountainCarContinuous-v0`` 90, each made by
  ``gymnasium.make(task)`` (its default time limit).
* Learning steps are environment steps of the learning environment; evaluation steps are not
  counted. An evaluation is due after every ``eval_every`` learning steps, and after the last
  step when ``steps`` is not a multiple of it. The evaluation "at t" is of the policy after
  every update the learner makes with the data of its first t steps, before it takes step t+1.
* An evaluation (:func:`evaluate`) runs 10 episodes on a separate environment instance, reset
  with the seeds 10_000..10_009, with the deterministic action: the greedy action for a
  discrete space, the mean clipped to the box for a continuous one. Its score is the mean
  undiscounted return of the 10 episodes.
* ``steps_to_threshold``: the learning steps of the first evaluation whose mean return is at
  least the task's threshold (None if none is); ``reached`` is whether one is;
  ``final_return`` the last evaluation's mean. With ``stop_at_threshold`` learning stops at
  the first such evaluation.
* ``seconds``: wall time of learning, with the evaluations' time taken out. ``env_steps``:
  the learning steps taken.
* Every run returns a row (:func:`make_row`): ``task, method, library, seed,
  steps_to_threshold, reached, final_return, seconds, env_steps, curve`` with
  ``curve = [(env_steps, eval_mean_return), ...]``, plus ``settings`` and method-specific
  columns.

Linear methods get a feature map ``features(obs) -> np.ndarray`` (float64, fixed length d);
:func:`placeholder_features` is a stand-in (a bias and the observation scaled to [-1, 1]).

MushroomRL details
------------------
* ``mushroom_rl.environments.Gym`` is None in 1.10 with Gymnasium (it imports ``gym``), so
  :class:`GymnasiumMDP` adapts a Gymnasium environment: ``absorbing = terminated``, the
  episode ends on terminated or truncated (MushroomRL's ``Core`` ends it on absorbing or at
  ``MDPInfo.horizon``, which is the environment's ``max_episode_steps``, the step at which
  Gymnasium's ``TimeLimit`` truncates), the state MushroomRL sees is ``features(obs)``,
  continuous actions are clipped to the box before the environment sees them (the policy's
  density and gradient are of the unclipped draw).
* MushroomRL 1.10 has no numpy parametric policy for discrete actions (``Boltzmann`` is a
  ``TDPolicy`` over a Q regressor, without weights or ``diff_log``; ``BoltzmannTorchPolicy`` is
  a ``TorchPolicy`` for the torch actor-critics), so :class:`LinearSoftmaxPolicy` is a minimal
  ``ParametricPolicy``: a linear softmax, one weight row per action. Continuous actions use
  ``DiagonalGaussianPolicy`` (learned standard deviations) or ``GaussianPolicy`` (fixed) over
  ``Regressor(LinearApproximator)``.
* Steps are counted exactly: one ``Core.learn(n_steps=steps, n_episodes_per_fit=k)`` call takes
  exactly ``steps`` environment steps (its loop runs while its step counter is below
  ``n_steps``), and a ``callback_step`` sees every step, so the evaluations are run from that
  callback (the one due at t in the call for step t+1, after the fit that step t may trigger;
  the last after ``learn`` returns). Learning is not cut into ``learn`` calls of
  ``eval_every`` steps, because every ``learn`` call resets the environment and drops the
  episodes not yet fitted. The episodes of a last unfinished batch are taken but never fitted.
* ``AdaptiveOptimizer(eps)``: ``PolicyGradient`` passes it one gradient, so each update moves
  the weights by exactly ``sqrt(eps)`` (Euclidean) along the gradient (eNAC's is natural),
  whatever its size. ``SGDOptimizer``/``AdamOptimizer`` take ``lr``.
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import time
from collections import deque
from typing import Any, Callable

import gymnasium as gym
import numpy as np

TASKS: dict[str, float] = {
    "CartPole-v1": 475.0,
    "Acrobot-v1": -100.0,
    "MountainCar-v0": -110.0,
    "Pendulum-v1": -200.0,
    "MountainCarContinuous-v0": 90.0,
}
EVAL_EPISODES = 10
EVAL_FIRST_SEED = 10_000
METHODS = ("ppo", "reinforce", "gpomdp", "gpomdp-padded", "enac")

Features = Callable[[np.ndarray], np.ndarray]
Act = Callable[[np.ndarray], Any]


# --------------------------------------------------------------------------------------------
# The protocol


def evaluate(env: gym.Env, act: Act, episodes: int = EVAL_EPISODES, first_seed: int = EVAL_FIRST_SEED) -> float:
    """Mean undiscounted return of ``episodes`` episodes of ``act`` (obs -> env action) on
    ``env``, reset with the seeds ``first_seed``, ``first_seed + 1``, ..."""
    total = 0.0
    for i in range(episodes):
        obs, _ = env.reset(seed=first_seed + i)
        done = False
        while not done:
            obs, reward, terminated, truncated, _ = env.step(act(obs))
            total += float(reward)
            done = terminated or truncated
    return total / episodes


def evaluation_points(steps: int, eval_every: int) -> list[int]:
    """The learning steps at which evaluations are due."""
    points = list(range(eval_every, steps + 1, eval_every))
    if not points or points[-1] != steps:
        points.append(steps)
    return points


class Record:
    """The curve of one run and the clock of its learning (evaluations taken out)."""

    def __init__(self, task: str) -> None:
        self.threshold = TASKS[task]
        self.curve: list[tuple[int, float]] = []
        self.steps_to_threshold: int | None = None
        self.eval_seconds = 0.0
        self.start = time.perf_counter()

    def add(self, steps: int, mean_return: float) -> bool:
        """Adds an evaluation; True when it is the first to reach the threshold."""
        self.curve.append((int(steps), float(mean_return)))
        if self.steps_to_threshold is None and mean_return >= self.threshold:
            self.steps_to_threshold = int(steps)
            return True
        return False

    def evaluate(self, steps: int, env: gym.Env, act: Act) -> bool:
        clock = time.perf_counter()
        first = self.add(steps, evaluate(env, act))
        self.eval_seconds += time.perf_counter() - clock
        return first

    def learning_seconds(self) -> float:
        return time.perf_counter() - self.start - self.eval_seconds


def make_row(task: str, method: str, library: str, seed: int, record: Record, seconds: float,
             env_steps: int, **extra: Any) -> dict[str, Any]:
    return {
        "task": task,
        "method": method,
        "library": library,
        "seed": int(seed),
        "steps_to_threshold": record.steps_to_threshold,
        "reached": record.steps_to_threshold is not None,
        "final_return": record.curve[-1][1] if record.curve else float("nan"),
        "seconds": float(seconds),
        "env_steps": int(env_steps),
        "curve": list(record.curve),
        **extra,
    }


# Fixed per-task bounds of the placeholder map: CartPole's velocities are unbounded in its
# observation space, so they get fixed ones; the others' observation spaces are finite.
_CARTPOLE_BOUNDS = np.array([2.4, 3.0, 0.21, 3.5])


def task_box(task: str) -> tuple[np.ndarray, np.ndarray]:
    """The fixed box a task's observation is clipped to before a feature map (CartPole: x 2.4,
    x_dot 3, angle 0.21, angle_dot 3.5; the others: their observation spaces, all finite)."""
    if task == "CartPole-v1":
        return -_CARTPOLE_BOUNDS, _CARTPOLE_BOUNDS.copy()
    space = gym.make(task).observation_space
    low, high = np.asarray(space.low, dtype=np.float64), np.asarray(space.high, dtype=np.float64)
    assert np.all(np.isfinite(low)) and np.all(np.isfinite(high)), task
    return low, high


def placeholder_features(task: str) -> Features:
    """A bias and the observation clipped to :func:`task_box` and scaled to [-1, 1]."""
    low, high = task_box(task)
    centre, half = (high + low) / 2.0, (high - low) / 2.0

    def features(obs: np.ndarray) -> np.ndarray:
        out = np.empty(centre.size + 1)
        out[0] = 1.0
        out[1:] = (np.clip(np.asarray(obs, dtype=np.float64), low, high) - centre) / half
        return out

    return features


def features_from_spec(task: str, spec: str | dict[str, Any] | None) -> Features:
    """The feature map a spec names: None or ``"placeholder"``: :func:`placeholder_features`;
    anything else (``"linear"``, ``{"name": "fourier", "order": 3}``, ...):
    ``offnac.features.FeatureMap(spec, low, high)`` over :func:`task_box`, the observation
    clipped to the box first, as the benchmark gives it to the project's agents. That needs the
    project's package in this environment (``scripts/bench-peers-env.sh --with-offnac``)."""
    if spec is None or spec == "placeholder":
        return placeholder_features(task)
    try:
        from offnac.features import FeatureMap
    except ImportError as e:
        raise RuntimeError(f"the feature map {spec!r} needs the project's package offnac in this environment "
                           "(scripts/bench-peers-env.sh --with-offnac installs it)") from e
    low, high = task_box(task)
    phi = FeatureMap(spec, low, high)

    def features(obs: np.ndarray) -> np.ndarray:
        return phi(np.clip(np.asarray(obs, dtype=np.float64), low, high))

    return features


# --------------------------------------------------------------------------------------------
# MushroomRL


def _mushroom_classes():
    from mushroom_rl.core import Environment, MDPInfo
    from mushroom_rl.policy import ParametricPolicy

    return Environment, MDPInfo, ParametricPolicy


def GymnasiumMDP(env: gym.Env, features: Features, gamma: float, seed: int):  # noqa: N802
    """A MushroomRL ``Environment`` around a Gymnasium one (see the module's docstring)."""
    from mushroom_rl.utils.spaces import Box, Discrete

    Environment, MDPInfo, _ = _mushroom_classes()

    class _GymnasiumMDP(Environment):
        def __init__(self) -> None:
            self.env = env
            self.features = features
            self.horizon = int(env.spec.max_episode_steps)
            d = len(features(np.zeros(env.observation_space.shape)))
            observation_space = Box(np.full(d, -np.inf), np.full(d, np.inf))
            self.discrete = isinstance(env.action_space, gym.spaces.Discrete)
            if self.discrete:
                action_space = Discrete(int(env.action_space.n))
            else:
                self.low = np.asarray(env.action_space.low, dtype=np.float64)
                self.high = np.asarray(env.action_space.high, dtype=np.float64)
                action_space = Box(self.low, self.high)
            super().__init__(MDPInfo(observation_space, action_space, gamma, self.horizon))
            self._next_seed: int | None = seed
            self.steps = 0
            self._episode_steps = 0

        def reset(self, state=None):
            assert state is None, "initial states are not supported"
            obs, _ = self.env.reset(seed=self._next_seed)
            self._next_seed = None
            self._episode_steps = 0
            return self.features(obs)

        def step(self, action):
            a = int(action[0]) if self.discrete else np.clip(action, self.low, self.high)
            obs, reward, terminated, truncated, info = self.env.step(a)
            self.steps += 1
            self._episode_steps += 1
            if truncated and not terminated and self._episode_steps != self.horizon:
                raise RuntimeError("the environment truncated an episode before the horizon")
            return self.features(obs), float(reward), bool(terminated), info

        def seed(self, seed):  # the first reset's seed is given to the constructor
            self._next_seed = seed

    return _GymnasiumMDP()


def LinearSoftmaxPolicy(n_features: int, n_actions: int):  # noqa: N802
    """A linear softmax ``ParametricPolicy``: pi(a|s) proportional to exp(w_a . s), the weights
    ``(n_actions, n_features)`` flattened by rows, zero at the start (uniform)."""
    _, _, ParametricPolicy = _mushroom_classes()

    class _LinearSoftmaxPolicy(ParametricPolicy):
        def __init__(self) -> None:
            self._w = np.zeros((n_actions, n_features))
            self._add_save_attr(_w="numpy")

        def probabilities(self, state: np.ndarray) -> np.ndarray:
            z = self._w @ state
            z -= z.max()
            e = np.exp(z)
            return e / e.sum()

        def greedy(self, state: np.ndarray) -> int:
            return int(np.argmax(self._w @ state))

        def __call__(self, state, action=None):
            p = self.probabilities(state)
            return p if action is None else p[int(np.asarray(action).ravel()[0])]

        def draw_action(self, state):
            p = self.probabilities(state)
            a = int(np.searchsorted(np.cumsum(p), np.random.random(), side="right"))
            return np.array([min(a, n_actions - 1)])

        def diff_log(self, state, action):
            g = -np.outer(self.probabilities(state), state)
            g[int(np.asarray(action).ravel()[0])] += state
            return g.ravel()

        def set_weights(self, weights):
            self._w = np.asarray(weights, dtype=np.float64).reshape(n_actions, n_features).copy()

        def get_weights(self):
            return self._w.ravel().copy()

        @property
        def weights_size(self):
            return self._w.size

    return _LinearSoftmaxPolicy()


def GPOMDPPadded(mdp_info, policy, optimizer):  # noqa: N802
    """MushroomRL's ``GPOMDP`` with the per-step baseline and gradient taken over every episode
    of the batch, an ended one counted at each later step with reward 0 and its final
    ``sum grad log pi`` (the absorbing state's zero rewards), up to the batch's longest episode.

    MushroomRL 1.10's ``GPOMDP`` averages the baseline of step t over the episodes that reached
    t only; where every step's reward is the same (CartPole's +1, MountainCar's -1) each term
    ``r_t - b_t`` is then 0 and so is the gradient (about 1e-16 on CartPole), so the library's
    method does not learn there. This variant (method ``gpomdp-padded``) is not the library's
    code; ``gpomdp`` stays the library's.
    """
    from mushroom_rl.algorithms.policy_search import GPOMDP

    class _GPOMDPPadded(GPOMDP):
        def _compute_gradient(self, J):
            episodes = self.list_sum_d_log_pi_ep
            n, horizon = len(episodes), max(len(e) for e in episodes)
            s = np.zeros((n, horizon, self.policy.weights_size))
            r = np.zeros((n, horizon))
            for i, (grads, rewards) in enumerate(zip(episodes, self.list_reward_ep)):
                s[i, :len(grads)] = grads
                s[i, len(grads):] = grads[-1]
                r[i, :len(rewards)] = rewards
            s2 = np.square(s)
            with np.errstate(divide="ignore", invalid="ignore"):
                baseline = (r[:, :, None] * s2).sum(axis=0) / s2.sum(axis=0)
            baseline[~np.isfinite(baseline)] = 0.0
            grad = (s * (r[:, :, None] - baseline[None])).sum(axis=1).mean(axis=0)
            self.list_reward_ep, self.list_sum_d_log_pi_ep = [], []
            self.baseline_num, self.baseline_den = [], []
            return grad

    return _GPOMDPPadded(mdp_info, policy, optimizer)


class _Stop(Exception):
    pass


def make_optimizer(optimizer: str, alpha: float):
    """``adaptive``: ``AdaptiveOptimizer(eps=alpha)`` (each step of norm sqrt(alpha));
    ``sgd``/``adam``: ``SGDOptimizer``/``AdamOptimizer(lr=alpha)``."""
    from mushroom_rl.utils.optimizers import AdamOptimizer, AdaptiveOptimizer, SGDOptimizer

    if optimizer == "adaptive":
        return AdaptiveOptimizer(eps=float(alpha))
    if optimizer == "sgd":  # lr must be a float: an int is taken for a Parameter object
        return SGDOptimizer(lr=float(alpha))
    if optimizer == "adam":
        return AdamOptimizer(lr=float(alpha))
    raise ValueError(f"unknown optimizer {optimizer!r} (adaptive, sgd, adam)")


DEFAULT_ALPHA = {"adaptive": 1e-2, "sgd": 1e-3, "adam": 1e-2}


def run_mushroom(task: str, method: str, seed: int = 0, steps: int = 50_000, eval_every: int = 5_000, *,
                 features: Features | str | dict[str, Any] | None = None, optimizer: str = "adaptive",
                 alpha: float | None = None,
                 episodes_per_fit: int = 10, gamma: float = 0.99, init_std: float | None = None,
                 learn_std: bool = True, stop_at_threshold: bool = False) -> dict[str, Any]:
    """One run of MushroomRL's ``reinforce``, ``gpomdp`` or ``enac`` (or :func:`GPOMDPPadded`,
    ``gpomdp-padded``) on ``task``.

    Args:
        features: the feature map, a callable or a spec for :func:`features_from_spec` (default
            :func:`placeholder_features`); the policy is linear in it.
        optimizer, alpha: :func:`make_optimizer` (alpha's default by optimizer:
            :data:`DEFAULT_ALPHA`).
        episodes_per_fit: episodes per gradient estimate and update (at least 2).
        gamma: the discount of MushroomRL's returns (``MDPInfo.gamma``).
        init_std: continuous tasks: the Gaussian's initial standard deviation (default half the
            box's half-width); ``learn_std``: learned (``DiagonalGaussianPolicy``) or fixed
            (``GaussianPolicy``).
        stop_at_threshold: stop learning at the first evaluation that reaches the threshold.

    Seeds: ``numpy.random.seed(seed mod 2^32)`` (MushroomRL's policies draw from numpy's global
    generator, whose legacy seeding takes 32 bits), ``torch.manual_seed(seed)``, the learning
    environment's first reset with
    ``seed`` (the later ones continue its generator).
    """
    import torch
    from mushroom_rl.algorithms.policy_search import GPOMDP, REINFORCE, eNAC
    from mushroom_rl.approximators import Regressor
    from mushroom_rl.approximators.parametric import LinearApproximator
    from mushroom_rl.core import Core
    from mushroom_rl.policy import DiagonalGaussianPolicy, GaussianPolicy

    algorithms = {"reinforce": REINFORCE, "gpomdp": GPOMDP, "gpomdp-padded": GPOMDPPadded, "enac": eNAC}
    if method not in algorithms:
        raise ValueError(f"unknown MushroomRL method {method!r}")
    if episodes_per_fit < 2:
        raise ValueError("MushroomRL's policy gradients need at least 2 episodes per fit")
    alpha = DEFAULT_ALPHA.get(optimizer, 0.0) if alpha is None else float(alpha)
    optimiser = make_optimizer(optimizer, alpha)
    if callable(features):
        spec: Any = "callable"
    else:
        spec = "placeholder" if features is None else features
        features = features_from_spec(task, features)

    np.random.seed(seed % 2**32)
    torch.manual_seed(seed)
    mdp = GymnasiumMDP(gym.make(task), features, gamma, seed)
    eval_env = gym.make(task)
    d = mdp.info.observation_space.shape[0]

    settings: dict[str, Any] = {"optimizer": optimizer, "alpha": alpha, "episodes_per_fit": episodes_per_fit,
                                "gamma": gamma, "features": spec, "n_features": d}
    if mdp.discrete:
        policy = LinearSoftmaxPolicy(d, mdp.info.action_space.n)
        settings["policy"] = "LinearSoftmaxPolicy"

        def act(obs):
            return policy.greedy(features(obs))
    else:
        n_actions = mdp.low.size
        mean = Regressor(LinearApproximator, input_shape=(d,), output_shape=(n_actions,))
        std = np.full(n_actions, 0.5 * (mdp.high - mdp.low) / 2.0) if init_std is None \
            else np.full(n_actions, float(init_std))
        if learn_std:
            policy = DiagonalGaussianPolicy(mean, std)
        else:
            policy = GaussianPolicy(mean, np.diag(std**2))
        settings.update(policy=type(policy).__name__, init_std=std.tolist())
        low, high = mdp.low, mdp.high

        def act(obs):
            return np.clip(np.reshape(mean.predict(features(obs)), -1), low, high).astype(np.float32)

    agent = algorithms[method](mdp.info, policy, optimiser)
    record = Record(task)
    points = set(evaluation_points(steps, eval_every))
    state = {"n": 0, "pending": None}

    def on_step(_sample) -> None:
        state["n"] += 1
        if state["pending"] is not None:
            t, state["pending"] = state["pending"], None
            if record.evaluate(t, eval_env, act) and stop_at_threshold:
                raise _Stop
        if state["n"] in points:
            state["pending"] = state["n"]

    core = Core(agent, mdp, callback_step=on_step)
    record.start = time.perf_counter()
    try:
        core.learn(n_steps=steps, n_episodes_per_fit=episodes_per_fit, quiet=True)
        stopped = False
    except _Stop:
        stopped = True
    if state["pending"] is not None:
        record.evaluate(state["pending"], eval_env, act)
    seconds = record.learning_seconds()
    assert mdp.steps == state["n"], (mdp.steps, state["n"])
    return make_row(task, method, "mushroom_rl", seed, record, seconds, state["n"], stopped_at_threshold=stopped,
                    settings=settings)


# --------------------------------------------------------------------------------------------
# Stable-Baselines3


def run_ppo(task: str, seed: int = 0, steps: int = 50_000, eval_every: int = 5_000, *,
            stop_at_threshold: bool = False, ppo_kwargs: dict[str, Any] | None = None) -> dict[str, Any]:
    """One run of Stable-Baselines3's PPO (``PPO("MlpPolicy", env, seed=seed, device="cpu")``,
    every other setting at its default unless ``ppo_kwargs`` gives it), torch on one thread.

    Learning stops after exactly ``steps`` environment steps (a callback ends it; PPO's own
    ``learn(total_timesteps)`` would finish the rollout of 2048). The evaluation due at t runs in
    the callback of step t+1, so a PPO update at the end of the rollout holding step t is in it.
    Extra columns: ``rolling_training_return``, ``[(env_steps, mean)]`` at each evaluation, the
    mean return of the last (up to) 100 finished training episodes as SB3 logs it
    (``ep_info_buffer``, fed by its ``Monitor``; kept here from the same ``Monitor`` infos, so
    it includes an episode that ended at the step itself); ``steps_to_rolling_threshold``, the
    learning step at which an episode ended that brought the mean of the last 100 (a full
    window) to the threshold.
    """
    import torch
    from stable_baselines3 import PPO
    from stable_baselines3.common.callbacks import BaseCallback

    torch.set_num_threads(1)
    threshold = TASKS[task]
    eval_env = gym.make(task)
    # SB3 seeds numpy's legacy generator too, which takes 32 bits.
    model = PPO("MlpPolicy", gym.make(task), seed=seed % 2**32, device="cpu", **(ppo_kwargs or {}))
    record = Record(task)
    points = set(evaluation_points(steps, eval_every))
    rolling: list[tuple[int, float | None]] = []

    def act(obs):
        return model.predict(obs, deterministic=True)[0]

    class Protocol(BaseCallback):
        def __init__(self) -> None:
            super().__init__()
            self.pending: tuple[int, float | None] | None = None
            self.window: deque[float] = deque(maxlen=100)
            self.steps_to_rolling: int | None = None
            self.stopped = False

        def rolling_mean(self) -> float | None:
            return float(np.mean(self.window)) if self.window else None

        def due(self, t: int, mean: float | None) -> bool:
            rolling.append((t, mean))
            return record.evaluate(t, eval_env, act)

        def _on_step(self) -> bool:
            n = self.model.num_timesteps
            for info in self.locals["infos"]:
                if "episode" in info:
                    self.window.append(float(info["episode"]["r"]))
                    if (self.steps_to_rolling is None and len(self.window) == 100
                            and np.mean(self.window) >= threshold):
                        self.steps_to_rolling = n
            if self.pending is not None:
                (t, mean), self.pending = self.pending, None
                if self.due(t, mean) and stop_at_threshold:
                    self.stopped = True
                    return False
            if n in points:
                self.pending = (n, self.rolling_mean())
            return n < steps

    callback = Protocol()
    record.start = time.perf_counter()
    model.learn(total_timesteps=steps + model.n_steps, callback=callback)
    if callback.pending is not None:
        callback.due(*callback.pending)
    seconds = record.learning_seconds()
    settings = {"policy": "MlpPolicy", "observation": "raw", "n_steps": model.n_steps, "batch_size": model.batch_size,
                "learning_rate": model.learning_rate if isinstance(model.learning_rate, float) else "schedule",
                "torch_threads": torch.get_num_threads(), **(ppo_kwargs or {})}
    return make_row(task, "ppo", "stable_baselines3", seed, record, seconds, model.num_timesteps,
                    rolling_training_return=rolling, steps_to_rolling_threshold=callback.steps_to_rolling,
                    stopped_at_threshold=callback.stopped, settings=settings)


def run(task: str, method: str, seed: int = 0, steps: int = 50_000, eval_every: int = 5_000,
        **kwargs: Any) -> dict[str, Any]:
    """Dispatch: ``ppo`` to :func:`run_ppo`, the others to :func:`run_mushroom`."""
    if task not in TASKS:
        raise ValueError(f"unknown task {task!r} ({', '.join(TASKS)})")
    if method == "ppo":
        return run_ppo(task, seed, steps, eval_every, **kwargs)
    return run_mushroom(task, method, seed, steps, eval_every, **kwargs)


def bare_steps_per_second(task: str = "CartPole-v1", steps: int = 200_000, seed: int = 0) -> float:
    """Environment steps per second of ``gymnasium.make(task)`` stepped bare with random
    actions drawn beforehand (resets included, as in learning)."""
    env = gym.make(task)
    env.action_space.seed(seed)
    actions = [env.action_space.sample() for _ in range(steps)]
    env.reset(seed=seed)
    clock = time.perf_counter()
    for a in actions:
        _, _, terminated, truncated, _ = env.step(a)
        if terminated or truncated:
            env.reset()
    return steps / (time.perf_counter() - clock)


def versions() -> dict[str, str]:
    import importlib

    out = {"python": sys.version.split()[0]}
    for name in ("gymnasium", "numpy", "mushroom_rl", "stable_baselines3", "torch", "cma"):
        try:
            out[name] = importlib.import_module(name).__version__
        except ImportError:
            out[name] = "missing"
    return out


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--task", required=True, choices=list(TASKS))
    parser.add_argument("--method", choices=METHODS)
    parser.add_argument("--bare-speed", type=int, metavar="STEPS",
                        help="only print the task's bare stepping speed with random actions over STEPS steps")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--steps", type=int, default=50_000)
    parser.add_argument("--eval-every", type=int, default=5_000)
    parser.add_argument("--optimizer", choices=("adaptive", "sgd", "adam"), default="adaptive",
                        help="MushroomRL methods: the gradient optimiser")
    parser.add_argument("--alpha", type=float, help="MushroomRL methods: the optimiser's eps or lr")
    parser.add_argument("--episodes-per-fit", type=int, default=10)
    parser.add_argument("--gamma", type=float, default=0.99)
    parser.add_argument("--init-std", type=float)
    parser.add_argument("--fixed-std", action="store_true", help="continuous tasks: GaussianPolicy, fixed std")
    parser.add_argument("--features", default="placeholder",
                        help="MushroomRL methods: the feature map, 'placeholder' or an offnac.features spec "
                             "as a name or JSON (PPO sees the raw observation and ignores it)")
    parser.add_argument("--stop-at-threshold", action="store_true")
    parser.add_argument("--out", help="write the row (with its curve) to this JSON file")
    args = parser.parse_args(argv)
    if args.bare_speed:
        print(json.dumps({"task": args.task, "bare_steps_per_second": round(bare_steps_per_second(
            args.task, args.bare_speed, args.seed), 1), "steps": args.bare_speed, "versions": versions()}))
        return 0
    if args.method is None:
        parser.error("--method is required")

    if args.method == "ppo":
        kwargs: dict[str, Any] = {"stop_at_threshold": args.stop_at_threshold}
    else:
        spec = json.loads(args.features) if args.features.lstrip().startswith("{") else args.features
        kwargs = {"features": spec, "optimizer": args.optimizer, "alpha": args.alpha,
                  "episodes_per_fit": args.episodes_per_fit,
                  "gamma": args.gamma, "init_std": args.init_std, "learn_std": not args.fixed_std,
                  "stop_at_threshold": args.stop_at_threshold}
    row = run(args.task, args.method, args.seed, args.steps, args.eval_every, **kwargs)
    row["versions"] = versions()
    row["cpu_count"] = os.cpu_count()
    short = {k: v for k, v in row.items() if k not in ("curve", "rolling_training_return", "versions")}
    short["steps_per_second"] = round(row["env_steps"] / row["seconds"], 1) if row["seconds"] > 0 else None
    short["curve"] = [(s, round(r, 2)) for s, r in row["curve"]]
    print(json.dumps(short))
    if args.out:
        with open(args.out, "w") as f:
            json.dump(row, f, indent=1)
    return 0


if __name__ == "__main__":
    sys.exit(main())
