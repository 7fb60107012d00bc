"""The paper's CPG impulse policies (eq. 28-33) on the environment's observations.

Each policy maps an observation of :class:`offnac.CrankCourseEnv` (one vector of 5, or an
N x 5 array) to the probabilities of the two actions, ``[P(a = 0), P(a = 1)]``, with the
impulse probability of eq. 29::

    p = 1 / (1 + exp(-Psi0 cos(Lambda - 1.5) + 10))

The Rust crate ``hier-policy`` computes Psi0; Lambda and nu are recovered from the
observation's cosines and sines.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
from numpy.typing import ArrayLike

from . import _native

#: The paper's parameters before learning (section 4.2, eq. 30 form): the robot soon hits a wall.
THETA_BEFORE: tuple[float, ...] = tuple(_native.THETA_BEFORE)
#: The paper's learned parameters (section 4.2, eq. 30 form): the robot passes the course.
THETA_AFTER: tuple[float, ...] = tuple(_native.THETA_AFTER)


def _observations(observation: ArrayLike) -> tuple[np.ndarray, bool]:
    """An N x 5 float64 array of observations and whether a single one was given."""
    x = np.asarray(observation)
    if x.dtype.kind not in "iuf":
        raise ValueError(f"observations must hold real numbers, got dtype {x.dtype}")
    if x.ndim not in (1, 2):
        raise ValueError(f"an observation is a vector of 5 (or an N x 5 array), got shape {x.shape}")
    single = x.ndim == 1
    return np.ascontiguousarray(x.reshape(1, -1) if single else x, dtype=np.float64), single


class _CpgPolicy:
    """What the flat and the hierarchical policy share: probabilities and sampling."""

    _native: _native.NativePolicy

    @property
    def theta(self) -> np.ndarray:
        """The parameters theta (a copy)."""
        return np.array(self._native.theta)

    def impulse_probability(self, observation: ArrayLike) -> float | np.ndarray:
        """p of eq. 29: a float for one observation, an array of N for N x 5."""
        x, single = _observations(observation)
        p = self._native.impulse_probabilities(x)
        return float(p[0]) if single else p

    def impulse_probability_at(self, lambda_: float, d: float, nu: float) -> float:
        """p of eq. 29 at the paper's state (Lambda, d, nu)."""
        return self._native.impulse_probability_at(float(lambda_), float(d), float(nu))

    def action_probabilities(self, observation: ArrayLike) -> np.ndarray:
        """``[1 - p, p]`` (shape 2), or N x 2 for N observations."""
        x, single = _observations(observation)
        p = self._native.impulse_probabilities(x)
        probabilities = np.stack([1.0 - p, p], axis=-1)
        return probabilities[0] if single else probabilities

    __call__ = action_probabilities

    def sample(self, observation: ArrayLike, rng: np.random.Generator) -> int | np.ndarray:
        """a ~ Bernoulli(p) (eq. 28) with one uniform draw per observation from ``rng``."""
        x, single = _observations(observation)
        p = self._native.impulse_probabilities(x)
        u = rng.random(len(p))
        actions = (u < p).astype(np.int64)
        return int(actions[0]) if single else actions


class FlatCpgPolicy(_CpgPolicy):
    """The flat CPG policy: eq. 30 (``basis="four"``, 4 parameters over the eight Gaussians
    of section 4.1) or eq. 33 (``basis="thirty_two"``, the 32 leaf Gaussians of Table 3).

    With a wall close on the right (nu = 5.5), theta_after fires where cos(Lambda - 1.5) > 0,
    which turns the robot left, and keeps still at the opposite phase:

    >>> policy = FlatCpgPolicy(THETA_AFTER)
    >>> policy.impulse_probability_at(1.5, 0.2, 5.5) > 0.99
    True
    >>> policy.impulse_probability_at(1.5 + 3.1416, 0.2, 5.5) < 1e-9
    True
    """

    def __init__(self, theta: Sequence[float] | np.ndarray = THETA_AFTER, basis: str = "four") -> None:
        self._native = _native.NativePolicy.flat([float(v) for v in np.ravel(theta)], basis)
        self.basis = basis

    def __repr__(self) -> str:
        return f"FlatCpgPolicy(theta={list(self._native.theta)}, basis={self.basis!r})"


class HierarchicalCpgPolicy(_CpgPolicy):
    """The hierarchical CPG policy of section 4.3 (eq. 31-32): 62 parameters theta^n_i on a
    binary tree of height 5 over the 32 leaf Gaussians, layer by layer from the top."""

    def __init__(self, theta: Sequence[float] | np.ndarray) -> None:
        self._native = _native.NativePolicy.hierarchical([float(v) for v in np.ravel(theta)])

    @staticmethod
    def initial_theta(top: tuple[float, float] = (-5.0, -5.0)) -> np.ndarray:
        """The paper's initial parameters: layer 1 = ``top`` (wall on the left, wall on the
        right), every lower layer 1."""
        return np.array(_native.NativePolicy.initial_hierarchical_theta([float(top[0]), float(top[1])]))

    def __repr__(self) -> str:
        return f"HierarchicalCpgPolicy(theta={list(self._native.theta)})"
