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


#: Accepted start distributions (``start`` argument).
STARTS = ("first_straight", "two_sections")
#: Range of ``width`` and ``height`` of the picture, in pixels.
RENDER_MIN, RENDER_MAX = 16, 4096
#: Most sub-environments of one vector environment (each holds a simulator of tens of kB and
#: steps at about 8 us; more would not fit a step into a useful time).
MAX_NUM_ENVS = 65_536
#: Most threads of one vector environment.
MAX_NUM_THREADS = 1024


def _integer(name: str, value: Any, low: int, high: int | None = None) -> int:
    """``value`` as an int in [low, high]: a Python or numpy integer, never a bool, a float
    or a string; otherwise ``ValueError`` naming the argument and the value."""
    if isinstance(value, np.ndarray) and value.shape == ():
        value = value.item()
    if isinstance(value, (bool, np.bool_)) or not isinstance(value, (int, np.integer)):
        raise ValueError(f"{name} must be an integer, got {value!r} ({type(value).__name__})")
    value = int(value)
    if value < low or (high is not None and value > high):
        bounds = f"at least {low}" if high is None else f"from {low} to {high}"
        raise ValueError(f"{name} must be {bounds}, got {value}")
    return value


def _real(name: str, value: Any) -> float:
    """``value`` as a finite float: a Python or numpy real number, never a bool or a string."""
    if isinstance(value, np.ndarray) and value.shape == ():
        value = value.item()
    if isinstance(value, (bool, np.bool_)) or not isinstance(value, (int, float, np.integer, np.floating)):
        raise ValueError(f"{name} must be a real number, got {value!r} ({type(value).__name__})")
    value = float(value)
    if not np.isfinite(value):
        raise ValueError(f"{name} must be finite, got {value}")
    return value


def _start(value: Any) -> str:
    if not isinstance(value, str) or value not in STARTS:
        raise ValueError(
            f"start must be one of {list(STARTS)} (the start distribution), got {value!r}"
        )
    return value


def _render_size(name: str, value: Any) -> int:
    return _integer(name, value, RENDER_MIN, RENDER_MAX)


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

    The environment can be pickled and deep-copied (for ``gymnasium.vector.AsyncVectorEnv``
    and ``multiprocessing``), before, during and between episodes. A copy keeps the
    constructor's arguments, :attr:`np_random` with its state, and the episode in progress:
    the native task is rebuilt from the arguments and the episode is replayed from its task
    seed and its actions (the simulator is deterministic, so the copy's state is the
    original's bit for bit, and both go on identically). Replaying costs about the time the
    episode took to step (some 8 us per step); the record is one byte per step.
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
        self.pass_reward = _real("pass_reward", pass_reward)
        self._passes = 0
        self.start = _start(start)
        self._core = _native.CrankCore(self.start)
        self.render_mode = render_mode
        self.width = _render_size("width", width)
        self.height = _render_size("height", height)
        self.observation_space = observation_space()
        self.action_space = spaces.Discrete(2)

    def __getstate__(self) -> dict[str, Any]:
        state = self.__dict__.copy()
        del state["_core"]
        # (task seed, actions as bytes) of the episode in progress, or None before any reset.
        state["_episode"] = self._core.history()
        return state

    def __setstate__(self, state: dict[str, Any]) -> None:
        state = dict(state)
        episode = state.pop("_episode")
        self.__dict__.update(state)
        self._core = _native.CrankCore(self.start)
        if episode is not None:
            self._core.replay(*episode)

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
        self.pass_reward = _real("pass_reward", pass_reward)
        self.num_envs = _integer("num_envs", num_envs, 1, MAX_NUM_ENVS)
        self.num_threads = _integer("num_threads", num_threads, 1, MAX_NUM_THREADS)
        if max_episode_steps is not None:
            if isinstance(max_episode_steps, (int, np.integer)) and max_episode_steps == -1:
                # gymnasium.make's convention: -1 means no time limit.
                max_episode_steps = None
            else:
                max_episode_steps = _integer("max_episode_steps", max_episode_steps, 1, 2**63 - 1)
        self.max_episode_steps = max_episode_steps
        self.start = _start(start)
        self.render_mode = render_mode
        self.width = _render_size("width", width)
        self.height = _render_size("height", height)
        self._core = _native.CrankVectorCore(
            self.num_envs, self.start, max_episode_steps, self.num_threads
        )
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
            raise RuntimeError("no episode has begun: call reset() before step()")
        return rng

    def __getstate__(self) -> dict[str, Any]:
        raise TypeError(
            "CrankCourseVectorEnv cannot be pickled or copied (it owns its worker threads): "
            "make it in the process that uses it, or pickle CrankCourseEnv instances"
        )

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

    It can be pickled and deep-copied before its first reset (the copy is made anew from
    ``experiment``, with :attr:`np_random` as it was), not after: its task lives across
    episodes, and replaying a reproduction's history is not offered. Pickling it after a
    reset raises ``TypeError``.
    """

    metadata = {"render_modes": [], "render_fps": 50}

    def __init__(self, experiment: str = "table1") -> None:
        if not isinstance(experiment, str):
            raise ValueError(
                f"experiment must be \"table1\", \"table2\" or \"table4\", got {experiment!r}"
            )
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

    def __getstate__(self) -> dict[str, Any]:
        if self._has_task:
            raise TypeError(
                "CrankCoursePaperEnv can be pickled or copied only before its first reset: "
                "its task and start-state generator live across episodes"
            )
        state = self.__dict__.copy()
        del state["_core"], state["step_raw"]
        return state

    def __setstate__(self, state: dict[str, Any]) -> None:
        self.__dict__.update(state)
        self._core = _native.CrankPaperCore(self.experiment)
        self.step_raw = self._core.step_raw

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
