"""Type stubs of the extension module ``offnac._native`` (crates/offnac-python).

The public API is the Python package around it (``offnac``, ``offnac.critics``); these classes
are its native cores.
"""

from typing import Any

import numpy as np
import numpy.typing as npt

__version__: str
OBSERVATION_DIM: int
D_MAX: float
THETA_BEFORE: list[float]
THETA_AFTER: list[float]

class CrankCore:
    """One crank-course task, seeded anew at every reset."""

    def __init__(self, start: str) -> None: ...
    def reset(self, seed: int) -> tuple[npt.NDArray[np.float32], dict[str, Any]]: ...
    def step(
        self, action: int
    ) -> tuple[npt.NDArray[np.float32], float, bool, bool, dict[str, Any]]: ...
    def raw_observation(self) -> tuple[float, float, float]: ...
    def steps(self) -> int: ...
    def history(self) -> tuple[int, bytes] | None: ...
    def replay(self, seed: int, actions: bytes) -> None: ...
    def render(self, width: int, height: int) -> npt.NDArray[np.uint8]: ...

class CrankVectorCore:
    """N crank-course tasks stepped together, on a thread pool when num_threads > 1."""

    def __init__(
        self, num_envs: int, start: str, max_episode_steps: int | None, num_threads: int
    ) -> None: ...
    def step(
        self,
        actions: npt.NDArray[np.int64],
        reset_seeds: npt.NDArray[np.uint64],
        reset_mask: npt.NDArray[np.bool_],
    ) -> tuple[
        npt.NDArray[np.float32],
        npt.NDArray[np.float64],
        npt.NDArray[np.bool_],
        npt.NDArray[np.bool_],
        dict[str, Any],
    ]: ...
    def steps(self) -> list[int]: ...
    def render(self, index: int, width: int, height: int) -> npt.NDArray[np.uint8]: ...

class NativePolicy:
    """A CPG impulse policy: flat (eq. 30 or eq. 33) or hierarchical (eq. 31-32)."""

    @staticmethod
    def flat(theta: list[float], basis: str) -> NativePolicy: ...
    @staticmethod
    def hierarchical(theta: list[float]) -> NativePolicy: ...
    @staticmethod
    def initial_hierarchical_theta(top: list[float]) -> list[float]: ...
    @property
    def theta(self) -> list[float]: ...
    def impulse_probability_at(self, lambda_: float, d: float, nu: float) -> float: ...
    def impulse_probabilities(
        self, observations: npt.NDArray[np.float64]
    ) -> npt.NDArray[np.float64]: ...

class NativeCritic:
    """Off-policy LSTDQ(lambda) / LSTD-Q(lambda), in batch or recursive (Sherman-Morrison)."""

    def __init__(
        self, dim: int, gamma: float, lam: float, delta: float, restart: str, recursive: bool
    ) -> None: ...
    def add_q(
        self,
        features: npt.NDArray[np.float64],
        rewards: npt.NDArray[np.float64],
        rho: npt.NDArray[np.float64] | None,
        start_weights: npt.NDArray[np.float64] | None,
        end: str,
    ) -> None: ...
    def add_advantage(
        self,
        state_features: npt.NDArray[np.float64],
        advantage_features: npt.NDArray[np.float64],
        rewards: npt.NDArray[np.float64],
        rho: npt.NDArray[np.float64] | None,
        start_weights: npt.NDArray[np.float64] | None,
        end: str,
    ) -> None: ...
    def statistics(
        self,
    ) -> tuple[npt.NDArray[np.float64], npt.NDArray[np.float64], int, int]: ...
    def solve(self, max_condition: float | None = None) -> tuple[npt.NDArray[np.float64], float]: ...
    def weights(self) -> npt.NDArray[np.float64]: ...
    def inverse(self) -> npt.NDArray[np.float64]: ...
    def b(self) -> npt.NDArray[np.float64]: ...
    def counts(self) -> tuple[int, int]: ...

def rust_step_seconds(start: str, seed: int, steps: int, actions: list[int]) -> float:
    """Wall time of `steps` task steps in a Rust loop (the speed script's baseline)."""

def rust_vector_seconds(
    start: str,
    seed: int,
    num_envs: int,
    num_threads: int,
    max_episode_steps: int | None,
    steps: int,
    actions: list[int],
) -> float:
    """Wall time of `steps` vector steps in a Rust loop (the vector form's baseline)."""

class NativeAgent:
    """nac's off-NAC or on-NAC learner driving a Gymnasium environment (``offnac.agents``)."""

    def __init__(
        self,
        method: str,
        observation_dim: int,
        n_actions: int | None,
        action_low: list[float] | None,
        action_high: list[float] | None,
        normalise: bool,
        observation_low: list[float] | None,
        observation_high: list[float] | None,
        features: dict[str, Any],
        constants: dict[str, Any],
        seed: int,
    ) -> None: ...
    @staticmethod
    def paper(method: str, seed: int, profile: str = "tuned") -> NativeAgent: ...
    @property
    def n_actions(self) -> int | None: ...
    @property
    def task_seed(self) -> int | None: ...
    @property
    def num_timesteps(self) -> int: ...
    def run_episode(self, env: Any, max_env_steps: int) -> dict[str, Any]: ...
    def predict(self, observation: Any, deterministic: bool) -> Any: ...
    def theta(self) -> list[float]: ...
    def set_theta(self, theta: list[float]) -> None: ...
    def normaliser_state(self) -> tuple[float, list[float], list[float]] | None: ...
    def set_normaliser_state(self, count: float, mean: list[float], variance: list[float]) -> None: ...
    def freeze_normaliser(self, frozen: bool) -> None: ...

class CrankPaperCore:
    """The crank course under the paper's episode protocol (``CrankCoursePaperEnv``)."""

    def __init__(self, experiment: str = "table1") -> None: ...
    def reset(
        self, seed: int | None, continue_: bool
    ) -> tuple[npt.NDArray[np.float32], dict[str, Any]]: ...
    def can_continue(self) -> bool: ...
    def step(
        self, action: int
    ) -> tuple[npt.NDArray[np.float32], float, bool, bool, dict[str, Any]]: ...
    def step_raw(self, action: int) -> tuple[float, float, float, float, bool, bool, bool, bool]: ...

def rust_paper_run_seconds(
    method: str, seed: int, episodes: int, profile: str = "tuned"
) -> tuple[float, list[list[float]]]:
    """Wall time of a reproduction run's first `episodes` episodes in Rust alone, and theta
    after each (the Python agent's speed baseline)."""
