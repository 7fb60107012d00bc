"""Off-NAC, on-NAC and the episodic policy-gradient baselines (REINFORCE, GPOMDP, eNAC) as
agents for any Gymnasium environment, shaped like Stable-Baselines3.

The Rust learner does the learning (trajectory store, importance weights, critic, step rules,
exploration meta-control, start weights, feature map, observation normaliser); Python only
steps the environment, with the GIL released while Rust works. ``docs/agents.md`` has the API,
the feature maps, the defaults and why they were chosen.

Example::

    import gymnasium as gym
    from offnac.agents import OffNAC

    agent = OffNAC(gym.make("CartPole-v1"), seed=1).learn(100_000)
    action, _ = agent.predict(observation, deterministic=True)
"""

from __future__ import annotations

import csv
import json
from pathlib import Path
from typing import Any, Callable

import gymnasium as gym
import numpy as np
from gymnasium import spaces

from . import _native

__all__ = ["OffNAC", "OnNAC", "Reinforce", "GPOMDP", "ENAC", "FEATURES"]

#: The feature maps and their parameters (``features={"name": "fourier", "order": 3}``).
FEATURES = {
    "linear": {},
    "fourier": {"order": 3, "coupled": True},
    "rbf": {"per_dim": 5, "width": 0.2},
    "tiles": {"tilings": 8, "tiles": 4},
}

_SEED_HIGH = 2**63


def _features_spec(features: str | dict[str, Any]) -> dict[str, Any]:
    if isinstance(features, str):
        features = {"name": features}
    if not isinstance(features, dict) or "name" not in features:
        raise ValueError(
            f"features must be one of {sorted(FEATURES)} or a dict with a 'name', got {features!r}"
        )
    name = features["name"]
    if name not in FEATURES:
        raise ValueError(f"features: unknown map {name!r}; expected one of {sorted(FEATURES)}")
    unknown = set(features) - {"name"} - set(FEATURES[name])
    if unknown:
        raise ValueError(
            f"features: {name!r} takes {sorted(FEATURES[name])}, not {sorted(unknown)}"
        )
    return dict(features)


class _Agent:
    """What OffNAC and OnNAC share; see :class:`OffNAC`."""

    _method = "off"

    def __init__(
        self,
        env: gym.Env | None,
        *,
        features: str | dict[str, Any] = "linear",
        normalise: bool = True,
        seed: int | None = None,
        _native_agent: Any = None,
        _spaces: tuple[spaces.Space, spaces.Space] | None = None,
        **constants: Any,
    ) -> None:
        if seed is None:
            seed = int(np.random.default_rng().integers(_SEED_HIGH))
        if isinstance(seed, bool) or not isinstance(seed, (int, np.integer)) or seed < 0:
            raise ValueError(f"seed must be a non-negative integer, got {seed!r}")
        self.seed = int(seed)
        self.env = env
        self.features = _features_spec(features)
        self.normalise = bool(normalise)
        # Every constant is checked by the Rust learner that uses it.
        self.constants = dict(constants)
        self._paper = False
        #: One dict per learning episode (return, steps, eta_norm, ess, sigma, step_length, ...).
        self.log: list[dict[str, Any]] = []
        if _native_agent is not None:
            self._native = _native_agent
            self.observation_space, self.action_space = _spaces or (None, None)
            return
        if env is None:
            raise ValueError("env: an environment is needed to build the agent")
        observation_space, action_space = env.observation_space, env.action_space
        self.observation_space, self.action_space = observation_space, action_space
        if not isinstance(observation_space, spaces.Box) or len(observation_space.shape) != 1:
            raise ValueError(
                f"env: the observation space must be a one-dimensional Box, got {observation_space}"
            )
        dim = int(observation_space.shape[0])
        low = np.asarray(observation_space.low, dtype=np.float64)
        high = np.asarray(observation_space.high, dtype=np.float64)
        if isinstance(action_space, spaces.Discrete):
            if int(action_space.start) != 0:
                raise ValueError(f"env: a Discrete action space must start at 0, got {action_space}")
            n_actions, a_low, a_high = int(action_space.n), None, None
        elif isinstance(action_space, spaces.Box) and len(action_space.shape) == 1:
            n_actions = None
            a_low = np.asarray(action_space.low, dtype=np.float64).tolist()
            a_high = np.asarray(action_space.high, dtype=np.float64).tolist()
        else:
            raise ValueError(
                f"env: the action space must be Discrete or a one-dimensional Box, got {action_space}"
            )
        if not self.normalise and not (np.isfinite(low).all() and np.isfinite(high).all()):
            raise ValueError(
                "normalise=False needs an observation space with finite bounds; "
                f"{observation_space} has infinite ones (keep normalise=True)"
            )
        self._native = _native.NativeAgent(
            self._method,
            dim,
            n_actions,
            a_low,
            a_high,
            self.normalise,
            low.tolist() if not self.normalise else None,
            high.tolist() if not self.normalise else None,
            self.features,
            self.constants,
            self.seed,
        )

    @property
    def num_timesteps(self) -> int:
        """Environment steps taken so far."""
        return int(self._native.num_timesteps)

    @property
    def theta(self) -> np.ndarray:
        """The target policy's parameters."""
        return np.array(self._native.theta())

    def learn(
        self,
        total_timesteps: int,
        callback: Callable[[dict[str, Any]], bool | None] | None = None,
        progress_bar: bool = False,
    ) -> "_Agent":
        """Learns for ``total_timesteps`` environment steps (a learner episode under way at the
        end is cut there; the next ``learn`` continues the environment's episode).

        ``callback(record)`` is called after every learning episode with its log record;
        returning ``False`` stops learning. ``progress_bar`` shows a tqdm bar when tqdm is
        installed (a line per 10 % otherwise).
        """
        if isinstance(total_timesteps, bool) or not isinstance(total_timesteps, (int, np.integer)) or total_timesteps < 0:
            raise ValueError(f"total_timesteps must be a non-negative integer, got {total_timesteps!r}")
        if self.env is None:
            raise ValueError("env: this agent has no environment; load it with env=...")
        target = self.num_timesteps + int(total_timesteps)
        bar = _Progress(int(total_timesteps)) if progress_bar else None
        start = self.num_timesteps
        while self.num_timesteps < target:
            record = self._native.run_episode(self._stepped(), target - self.num_timesteps)
            record["timesteps"] = self.num_timesteps
            self.log.append(record)
            if bar is not None:
                bar.update(self.num_timesteps - start)
            if callback is not None and callback(record) is False:
                break
        if bar is not None:
            bar.close()
        return self

    def learn_episodes(self, episodes: int) -> "_Agent":
        """Runs ``episodes`` learning episodes, whatever their length (the paper's protocol
        counts episodes, not steps)."""
        if isinstance(episodes, bool) or not isinstance(episodes, (int, np.integer)) or episodes < 0:
            raise ValueError(f"episodes must be a non-negative integer, got {episodes!r}")
        if self.env is None:
            raise ValueError("env: this agent has no environment; load it with env=...")
        for _ in range(int(episodes)):
            record = self._native.run_episode(self._stepped(), 2**62)
            record["timesteps"] = self.num_timesteps
            self.log.append(record)
        return self

    @classmethod
    def paper(
        cls, method: str = "off-nac", seed: int = 0, profile: str = "tuned", env: gym.Env | None = None
    ) -> "_Agent":
        """The learner of the reproduction's run ``seed`` of ``method`` (``"off-nac"`` or
        ``"on-nac"`` of Table 1): the flat CPG policy with its features and theta_0, the
        profile's constants and the same random numbers, on ``OffNac/CrankCoursePaper-v0``
        (made when ``env`` is None) with the paper's continuation of episodes. Its
        :meth:`learn_episodes` computes, episode by episode, the theta that ``cargo xtask
        reproduce table1`` computes for the run with that seed."""
        from .envs import CrankCoursePaperEnv

        native = _native.NativeAgent.paper(method, int(seed), profile)
        if env is None:
            env = gym.make("offnac:OffNac/CrankCoursePaper-v0")
        if not isinstance(env.unwrapped, CrankCoursePaperEnv):
            raise ValueError(f"env: the paper's run needs OffNac/CrankCoursePaper-v0, got {env}")
        agent = cls(None, seed=int(seed), _native_agent=native, _spaces=(env.observation_space, env.action_space))
        agent.env = env
        agent.method = method
        agent._paper = True
        return agent

    def _stepped(self) -> Any:
        """The environment the learner steps: the paper's crank course without Gymnasium's
        checking wrappers (its own class checks every call; it has no time limit to keep),
        through its lean ``step_raw``; any other environment as it was given."""
        if self._paper:
            return self.env.unwrapped
        return self.env

    def predict(
        self, observation: Any, state: Any = None, episode_start: Any = None, deterministic: bool = False
    ) -> tuple[Any, None]:
        """The action for ``observation`` (Stable-Baselines3's signature): the most probable
        action, or the mean of the Gaussian, when ``deterministic``; a draw otherwise."""
        return self._native.predict(observation, bool(deterministic)), None

    def episode_returns(self) -> list[float]:
        """The returns of the environment episodes that ended while learning, in order."""
        return [r for record in self.log for r in record["episode_returns"]]

    def save_log(self, path: str | Path) -> None:
        """Writes the log as CSV, one row per learning episode (theta and the lists as JSON)."""
        if not self.log:
            raise ValueError("the log is empty: nothing has been learned yet")
        fields = list(self.log[0]) + [k for k in ("timesteps",) if k not in self.log[0]]
        with open(path, "w", newline="") as f:
            writer = csv.DictWriter(f, fieldnames=fields)
            writer.writeheader()
            for record in self.log:
                writer.writerow(
                    {k: json.dumps(v) if isinstance(v, (list, tuple)) else v for k, v in record.items()}
                )

    def save(self, path: str | Path) -> None:
        """Saves the constructor's arguments, theta and the normaliser's statistics as JSON.
        The trajectory store is not saved (as Stable-Baselines3 leaves out its buffers)."""
        state = self._native.normaliser_state()
        data = {
            "format": "offnac-agent-1",
            "method": self._method,
            "seed": self.seed,
            "features": self.features,
            "normalise": self.normalise,
            "constants": self.constants,
            "observation_space": _space_dict(self.observation_space),
            "action_space": _space_dict(self.action_space),
            "theta": self._native.theta(),
            "normaliser": None if state is None else {"count": state[0], "mean": state[1], "variance": state[2]},
            "num_timesteps": self.num_timesteps,
        }
        Path(path).write_text(json.dumps(data))

    @classmethod
    def load(cls, path: str | Path, env: gym.Env | None = None) -> "_Agent":
        """An agent saved by :meth:`save`, acting with the saved theta and statistics (frozen
        until it learns again). ``env`` must have the saved spaces."""
        data = json.loads(Path(path).read_text())
        if data.get("format") != "offnac-agent-1":
            raise ValueError(f"{path}: not a saved off-NAC agent")
        if data["method"] != cls._method:
            raise ValueError(f"{path} holds an {data['method']}-policy agent, not {cls.__name__}")
        observation_space = _space_from(data["observation_space"])
        action_space = _space_from(data["action_space"])
        if env is not None and (env.observation_space != observation_space or env.action_space != action_space):
            raise ValueError(
                f"env: its spaces {env.observation_space}, {env.action_space} differ from the saved "
                f"{observation_space}, {action_space}"
            )
        shell = _SpacesOnly(observation_space, action_space)
        agent = cls(shell, features=data["features"], normalise=data["normalise"], seed=data["seed"], **data["constants"])
        agent.env = env
        agent._native.set_theta(data["theta"])
        if data["normaliser"] is not None:
            n = data["normaliser"]
            agent._native.set_normaliser_state(n["count"], n["mean"], n["variance"])
        return agent


class OffNAC(_Agent):
    """Off-policy natural actor-critic (the paper's Algorithm 2) on a Gymnasium environment.

    Args:
        env: an environment with a one-dimensional ``Box`` observation space and a
            ``Discrete`` or one-dimensional ``Box`` action space.
        features: the feature map: ``"linear"`` (a bias and the observation, the default),
            ``"fourier"``, ``"rbf"`` or ``"tiles"``, or a dict with ``name`` and its
            parameters (:data:`FEATURES`).
        normalise: normalise the observations online (clipped to [-3, 3]) before the feature
            map; with ``False`` the map uses the observation space's bounds, which must be
            finite.
        seed: the seed of the learner's random numbers and of the environment's first reset.
        **constants: ``alpha`` (0.3), ``step`` (``"fisher"``), ``damping`` (1e-3), ``gamma``
            (0.99), ``lambda_`` (0.99), ``delta`` (1e-3, per sample), ``capacity`` K (10),
            ``iterations`` M (1), ``sigma`` (0.1), ``max_steps`` (100,000), ...

    A discrete action space gets a linear softmax policy, a ``Box`` one a linear Gaussian
    with learned standard deviations (actions clipped to the box before the environment sees
    them; the density is of the unclipped draw).
    """

    _method = "off"


class OnNAC(_Agent):
    """On-policy natural actor-critic with forgetting ``beta`` (0.9), the paper's baseline;
    the same arguments as :class:`OffNAC` but ``capacity``, ``iterations`` and ``sigma``."""

    _method = "on"


class _Baseline(_Agent):
    """What the episodic policy-gradient baselines share (``docs/baselines.md``)."""

    @classmethod
    def paper(
        cls, method: str | None = None, seed: int = 0, profile: str = "tuned", env: gym.Env | None = None,
        **constants: Any,
    ) -> "_Agent":
        """The baseline on the crank course under the paper's protocol, from the start of
        Table 1's off-NAC run ``seed`` (the flat CPG policy, its theta_0, task seed and random
        numbers, its gamma and T); the step rule and the baseline's constants from
        ``constants``. ``method`` and ``profile`` must be left out (the class is the method)."""
        from .envs import CrankCoursePaperEnv

        if method is not None or profile != "tuned":
            raise ValueError(f"{cls.__name__}.paper takes the seed and constants only")
        native = _native.NativeAgent.paper_baseline(cls._method, int(seed), dict(constants))
        if env is None:
            env = gym.make("offnac:OffNac/CrankCoursePaper-v0")
        if not isinstance(env.unwrapped, CrankCoursePaperEnv):
            raise ValueError(f"env: the paper's run needs OffNac/CrankCoursePaper-v0, got {env}")
        agent = cls(None, seed=int(seed), _native_agent=native, _spaces=(env.observation_space, env.action_space))
        agent.constants = dict(constants)
        agent.env = env
        agent.method = cls._method
        agent._paper = True
        return agent


class Reinforce(_Baseline):
    """REINFORCE with the optimal constant baseline per component (Williams 1992; Peters and
    Schaal 2008): an update after every ``episodes_per_update`` (10) episodes of the target
    policy, g = (1/N) sum_i G_i (R_i - b). The same arguments as :class:`OffNAC` for the
    environment, features, seed and step rule (``step``, ``alpha``, ``damping``, ``gamma``,
    ``max_steps``); its own are ``episodes_per_update``, ``baseline`` (True) and, for
    :class:`ENAC`, ``ridge`` (1e-6 per episode)."""

    _method = "reinforce"


class GPOMDP(_Baseline):
    """GPOMDP (Baxter and Bartlett 2001) with the optimal time-dependent baseline per
    component: each reward weighted by the score of the actions before it. Arguments as
    :class:`Reinforce`."""

    _method = "gpomdp"


class ENAC(_Baseline):
    """Episodic natural actor-critic (Peters and Schaal 2008): the natural gradient w from
    the least-squares fit R_i ~ G_i' w + J over the batch. Arguments as :class:`Reinforce`."""

    _method = "enac"


class _SpacesOnly:
    """Stands in for an environment when an agent is loaded without one."""

    def __init__(self, observation_space: spaces.Space, action_space: spaces.Space) -> None:
        self.observation_space = observation_space
        self.action_space = action_space


def _space_dict(space: spaces.Space) -> dict[str, Any]:
    if isinstance(space, spaces.Discrete):
        return {"type": "Discrete", "n": int(space.n), "start": int(space.start)}
    if isinstance(space, spaces.Box):
        return {
            "type": "Box",
            "low": np.asarray(space.low, dtype=np.float64).tolist(),
            "high": np.asarray(space.high, dtype=np.float64).tolist(),
            "dtype": str(space.dtype),
        }
    raise ValueError(f"cannot save the space {space}")


def _space_from(d: dict[str, Any]) -> spaces.Space:
    if d["type"] == "Discrete":
        return spaces.Discrete(d["n"], start=d["start"])
    low = np.array([-np.inf if v is None else v for v in d["low"]], dtype=d["dtype"])
    high = np.array([np.inf if v is None else v for v in d["high"]], dtype=d["dtype"])
    return spaces.Box(low=low, high=high, dtype=d["dtype"])


class _Progress:
    """A tqdm bar when tqdm is installed, else a line per 10 %."""

    def __init__(self, total: int) -> None:
        self.total = total
        self.shown = 0
        try:
            from tqdm import tqdm  # type: ignore[import-not-found]

            self.bar = tqdm(total=total, unit="step")
        except ImportError:
            self.bar = None

    def update(self, done: int) -> None:
        if self.bar is not None:
            self.bar.update(done - self.bar.n)
        elif self.total and done * 10 // self.total > self.shown:
            self.shown = done * 10 // self.total
            print(f"{min(done, self.total)}/{self.total} steps", flush=True)

    def close(self) -> None:
        if self.bar is not None:
            self.bar.close()
