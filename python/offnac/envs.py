"""The crank course as a Gymnasium environment and its native vector form.

Observation, a float32 vector of 5 (see ``docs/python.md``)::

    (cos Lambda, sin Lambda, d, cos nu, sin nu)

Lambda is the CPG phase, d the distance from the sensor point to the nearest wall (m, clipped to
``[0, D_MAX]``; inside the course it never exceeds 1.06 m) and nu the angle from the direction
of travel to that wall, anticlockwise, so that (cos nu, sin nu) = (1, 0) means the wall is
straight ahead. The angles are given as cosine and sine so that the observation is continuous
where Lambda and nu wrap at 2 pi.

Action, ``Discrete(2)``: 0 keeps the CPG input at omega_0, 1 sends the impulse
omega_0 + pi / 15 (eq. 27).

Reward -1 on the step that brings a link into contact with a wall, which also terminates the
episode; otherwise 0. A pass through the exit puts the robot back at a start state and the
episode goes on (``info["passes"]`` counts the passes). Episodes are truncated by Gymnasium's
``TimeLimit`` (3000 steps, the paper's episode length, for the registered ids).
"""

from __future__ import annotations

from typing import Any, SupportsFloat

import gymnasium as gym
import numpy as np
from gymnasium import spaces
from gymnasium.utils import seeding
from gymnasium.vector import AutoresetMode, VectorEnv
from gymnasium.vector.utils import batch_space

from . import _native

#: Length of the observation vector.
OBSERVATION_DIM: int = _native.OBSERVATION_DIM
#: Upper bound of d in the observation (m).
D_MAX: float = _native.D_MAX

#: Default picture size of ``render_mode="rgb_array"`` (the course is 9 m x 12 m with margins).
RENDER_WIDTH = 450
RENDER_HEIGHT = 600

_SEED_HIGH = 2**63


def observation_space() -> spaces.Box:
    """The observation space of one environment: ``Box`` of 5 float32 with finite bounds."""
    low = np.array([-1.0, -1.0, 0.0, -1.0, -1.0], dtype=np.float32)
    high = np.array([1.0, 1.0, D_MAX, 1.0, 1.0], dtype=np.float32)
    return spaces.Box(low=low, high=high, dtype=np.float32)


def _check_render_mode(render_mode: str | None, allowed: list[str]) -> None:
    if render_mode is not None and render_mode not in allowed:
        raise ValueError(f"render_mode must be None or one of {allowed}, got {render_mode!r}")


class CrankCourseEnv(gym.Env[np.ndarray, np.int64]):
    """The snake robot of the paper's section 4 in the crank course (figure 3).

    Args:
        pass_reward: reward added for each pass through the exit (0 in the paper; 1 for
            ``OffNac/CrankCourseLong-v0``).
        start: ``"first_straight"`` (experiments 4.1-4.2: head at x ~ U[-0.4, 0.4], y = -1.37)
            or ``"two_sections"`` (experiment 4.3: half in the first straight, half in the
            horizontal section).
        render_mode: ``None`` or ``"rgb_array"`` (an H x W x 3 uint8 picture).
        width, height: size of the picture in pixels.

    ``reset(seed=...)`` seeds :attr:`np_random`; every reset draws the seed of the start-state
    generator of the Rust task from it, so the same seed gives the same trajectory for the
    same actions. ``info`` holds ``passes`` (this episode), ``contacts`` (wall contacts this
    episode, 0 or 1), ``head`` (the head link's centre, m) and ``progress`` (along the centre
    line, m).
    """

    metadata = {"render_modes": ["rgb_array"], "render_fps": 50}

    def __init__(
        self,
        start: str = "first_straight",
        render_mode: str | None = None,
        width: int = RENDER_WIDTH,
        height: int = RENDER_HEIGHT,
        pass_reward: float = 0.0,
    ) -> None:
        _check_render_mode(render_mode, self.metadata["render_modes"])
        pass_reward = float(pass_reward)
        if not np.isfinite(pass_reward):
            raise ValueError(f"pass_reward must be finite, got {pass_reward}")
        self.pass_reward = pass_reward
        self._passes = 0
        self._core = _native.CrankCore(start)
        self.start = start
        self.render_mode = render_mode
        self.width = int(width)
        self.height = int(height)
        self.observation_space = observation_space()
        self.action_space = spaces.Discrete(2)

    def reset(
        self, *, seed: int | None = None, options: dict[str, Any] | None = None
    ) -> tuple[np.ndarray, dict[str, Any]]:
        """Starts an episode from a start state drawn with :attr:`np_random`."""
        super().reset(seed=seed)
        self._passes = 0
        return self._core.reset(int(self.np_random.integers(_SEED_HIGH)))

    def step(
        self, action: np.int64 | int
    ) -> tuple[np.ndarray, SupportsFloat, bool, bool, dict[str, Any]]:
        """One control step (2 ms of simulated time): (obs, reward, terminated, truncated, info)."""
        observation, reward, terminated, truncated, info = self._core.step(_action_index(action))
        if self.pass_reward and info["passes"] > self._passes:
            reward += self.pass_reward * (info["passes"] - self._passes)
        self._passes = info["passes"]
        return observation, reward, terminated, truncated, info

    def render(self) -> np.ndarray | None:
        """The course and the robot as an H x W x 3 uint8 array (``render_mode="rgb_array"``)."""
        if self.render_mode is None:
            gym.logger.warn("render() was called without a render_mode; nothing is drawn")
            return None
        return self._core.render(self.width, self.height)

    def paper_observation(self) -> tuple[float, float, float]:
        """The current observation in the paper's terms, (Lambda, d, nu), in float64."""
        return self._core.raw_observation()


class CrankCourseVectorEnv(VectorEnv):
    """``num_envs`` crank courses stepped together in Rust, on ``num_threads`` threads.

    Created by ``gymnasium.make_vec("offnac:OffNac/CrankCourse-v0", num_envs=N,
    num_threads=2)``. Sub-environment i behaves exactly as a :class:`CrankCourseEnv` reset
    with seed ``seed + i`` and truncated after ``max_episode_steps`` steps, with Gymnasium's
    next-step autoreset: the step after an episode ends resets that sub-environment (its action
    is ignored, reward 0). ``max_episode_steps=None`` (or -1, as for ``gymnasium.make``) sets
    no time limit. ``info`` holds the arrays ``passes``, ``contacts``, ``head`` (N x 2)
    and ``progress``, each with its ``_key`` mask (always true).
    """

    metadata = {
        "render_modes": ["rgb_array"],
        "render_fps": 50,
        "autoreset_mode": AutoresetMode.NEXT_STEP,
    }

    def __init__(
        self,
        num_envs: int = 1,
        start: str = "first_straight",
        max_episode_steps: int | None = None,
        num_threads: int = 1,
        render_mode: str | None = None,
        width: int = RENDER_WIDTH,
        height: int = RENDER_HEIGHT,
        pass_reward: float = 0.0,
    ) -> None:
        _check_render_mode(render_mode, self.metadata["render_modes"])
        pass_reward = float(pass_reward)
        if not np.isfinite(pass_reward):
            raise ValueError(f"pass_reward must be finite, got {pass_reward}")
        self.pass_reward = pass_reward
        if max_episode_steps is not None and max_episode_steps < 0:
            # gymnasium.make's convention: -1 means no time limit.
            max_episode_steps = None
        self._core = _native.CrankVectorCore(
            int(num_envs), start, max_episode_steps, int(num_threads)
        )
        self.num_envs = int(num_envs)
        self.start = start
        self.max_episode_steps = max_episode_steps
        self.num_threads = int(num_threads)
        self.render_mode = render_mode
        self.width = int(width)
        self.height = int(height)
        self.single_observation_space = observation_space()
        self.single_action_space = spaces.Discrete(2)
        self.observation_space = batch_space(self.single_observation_space, self.num_envs)
        self.action_space = batch_space(self.single_action_space, self.num_envs)
        self._rngs: list[np.random.Generator | None] = [None] * self.num_envs
        self._autoreset = np.zeros(self.num_envs, dtype=bool)
        self._no_seeds = np.zeros(self.num_envs, dtype=np.uint64)
        self._passes = np.zeros(self.num_envs, dtype=np.int64)

    def reset(
        self,
        *,
        seed: int | list[int | None] | None = None,
        options: dict[str, Any] | None = None,
    ) -> tuple[np.ndarray, dict[str, Any]]:
        """Resets every sub-environment; an int seed gives sub-environment i the seed seed + i."""
        if seed is None:
            seeds: list[int | None] = [None] * self.num_envs
        elif isinstance(seed, (int, np.integer)):
            super().reset(seed=int(seed))
            seeds = [int(seed) + i for i in range(self.num_envs)]
        else:
            seeds = list(seed)
            if len(seeds) != self.num_envs:
                raise ValueError(
                    f"{len(seeds)} seeds were given for {self.num_envs} sub-environments"
                )
        for i, s in enumerate(seeds):
            if s is not None or self._rngs[i] is None:
                self._rngs[i], _ = seeding.np_random(s)
        task_seeds = np.array([self._rng(i).integers(_SEED_HIGH) for i in range(self.num_envs)], dtype=np.uint64)
        everyone = np.ones(self.num_envs, dtype=bool)
        actions = np.zeros(self.num_envs, dtype=np.int64)
        observations, _, _, _, info = self._core.step(actions, task_seeds, everyone)
        self._autoreset = np.zeros(self.num_envs, dtype=bool)
        self._passes = np.asarray(info["passes"], dtype=np.int64).copy()
        return observations, info

    def step(
        self, actions: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, dict[str, Any]]:
        """Steps every sub-environment (next-step autoreset for those whose episode ended)."""
        actions = np.asarray(actions)
        if actions.shape != (self.num_envs,) or actions.dtype.kind not in "iu":
            raise ValueError(
                f"actions must be {self.num_envs} integers, got shape {actions.shape} "
                f"and dtype {actions.dtype}"
            )
        mask = self._autoreset
        seeds = self._no_seeds
        if mask.any():
            seeds = self._no_seeds.copy()
            for i in np.flatnonzero(mask):
                seeds[i] = self._rng(int(i)).integers(_SEED_HIGH)
        result = self._core.step(actions.astype(np.int64, copy=False), seeds, mask)
        self._autoreset = result[2] | result[3]
        if self.pass_reward:
            passes = np.asarray(result[4]["passes"], dtype=np.int64)
            new = np.where(mask, 0, np.maximum(passes - self._passes, 0))
            self._passes = passes.copy()
            result = (result[0], result[1] + self.pass_reward * new, *result[2:])
        return result

    def _rng(self, i: int) -> np.random.Generator:
        """Sub-environment i's generator (made by the first reset)."""
        rng = self._rngs[i]
        if rng is None:
            raise RuntimeError("the vector environment must be reset before it is stepped")
        return rng

    def render(self) -> tuple[np.ndarray, ...] | None:
        """One picture per sub-environment (``render_mode="rgb_array"``)."""
        if self.render_mode is None:
            gym.logger.warn("render() was called without a render_mode; nothing is drawn")
            return None
        return tuple(
            self._core.render(i, self.width, self.height) for i in range(self.num_envs)
        )


class CrankCoursePaperEnv(gym.Env[np.ndarray, np.int64]):
    """The crank course under the paper's episode protocol (``OffNac/CrankCoursePaper-v0``).

    One Gymnasium episode is one episode of the paper's experiments (section 4.1): at most
    3000 control steps (then ``truncated``), a wall contact ends it (``terminated``, reward
    -1), a pass (reward 0; ``info["passed"]``) puts the robot back at a start state inside the
    episode. ``reset(options={"continue": True})`` continues from where the last episode
    stopped, as the paper does, unless it ended at a wall or the task judged the robot stuck
    (less than 5 cm of progress in the episode): then it begins at a start state, and
    ``info["continued"]`` says which. :meth:`can_continue` tells beforehand.

    The start-state generator is made once, by the reset that passes a ``seed`` (the first
    reset without one draws it from :attr:`np_random`), and kept across episodes, as a
    reproduction keeps it; ``experiment`` picks the task of ``"table1"`` (the default),
    ``"table2"`` or ``"table4"``. ``info["raw"]`` is (Lambda, d, nu) in float64.
    """

    metadata = {"render_modes": [], "render_fps": 50}

    def __init__(self, experiment: str = "table1") -> None:
        self._core = _native.CrankPaperCore(experiment)
        #: One control step for a learner that reads the paper's observation: (Lambda, d, nu,
        #: reward, terminated, truncated, contact, passed), without the Gymnasium observation
        #: and info dict (what ``OffNAC.paper`` calls).
        self.step_raw = self._core.step_raw
        self.experiment = experiment
        self.observation_space = observation_space()
        self.action_space = spaces.Discrete(2)
        self._has_task = False

    def reset(
        self, *, seed: int | None = None, options: dict[str, Any] | None = None
    ) -> tuple[np.ndarray, dict[str, Any]]:
        """Begins an episode (continuing the last with ``options={"continue": True}``)."""
        options = dict(options or {})
        unknown = set(options) - {"continue"}
        if unknown:
            raise ValueError(f"options: unknown keys {sorted(unknown)}; the only option is 'continue'")
        continue_ = options.get("continue", False)
        if not isinstance(continue_, (bool, np.bool_)):
            raise ValueError(f"options['continue'] must be True or False, got {continue_!r}")
        task_seed: int | None
        if seed is not None:
            if isinstance(seed, bool) or not isinstance(seed, (int, np.integer)) or seed < 0:
                raise ValueError(f"seed must be a non-negative integer, got {seed!r}")
            super().reset(seed=int(seed))
            # The seed is the task's own, so that a reproduction's task seed gives its run.
            task_seed = int(seed) % 2**64
        elif not self._has_task:
            super().reset()
            task_seed = int(self.np_random.integers(_SEED_HIGH))
        else:
            task_seed = None
        self._has_task = True
        return self._core.reset(task_seed, bool(continue_))

    def can_continue(self) -> bool:
        """Whether ``reset(options={"continue": True})`` would continue the last episode."""
        return bool(self._core.can_continue())

    def step(
        self, action: np.int64 | int
    ) -> tuple[np.ndarray, SupportsFloat, bool, bool, dict[str, Any]]:
        """One control step: (obs, reward, terminated, truncated, info)."""
        return self._core.step(_action_index(action))


def _action_index(action: Any) -> int:
    """An action as 0 or 1: an integer (Python or numpy), never a float or a string."""
    if isinstance(action, np.ndarray) and action.shape == ():
        action = action.item()
    if isinstance(action, (bool, np.bool_)) or not isinstance(action, (int, np.integer)):
        raise ValueError(f"invalid action {action!r}: the action must be the integer 0 or 1")
    return int(action)
