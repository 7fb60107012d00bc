"""Off-policy least-squares critics on numpy arrays (the Rust crate ``lstdq``).

A critic approximates Q(s, a) = phi(s, a)' w and finds w = (A + delta I)^{-1} b from
statistics that add over trajectories:

- :meth:`Critic.add`: off-policy LSTDQ(lambda), Algorithm 1, with per-decision importance
  ratios rho_t = pi(a_t|s_t) / b(a_t|s_t) and start weights g_t (eq. 20)::

      c_t = rho_t (c_{t-1} + g_t)          (restart="state", eq. 20; the default)
      c_t = rho_t c_{t-1} + g_t            (restart="algorithm1", line 7 as printed)
      z_t = gamma lambda rho_t z_{t-1} + c_t phi_t
      A   = sum_t z_t (phi_t - gamma rho_{t+1} phi_{t+1})',   b = sum_t z_t r_{t+1}

- :meth:`Critic.add_advantage`: off-policy LSTD-Q(lambda), section 2.4, with state features
  psi and advantage features: phi~_t = [psi_t; adv_t] in the trace, phi~_t - gamma
  [psi_{t+1}; 0] in the difference, without rho_{t+1};
- :class:`RecursiveCritic`: the same with (A + delta I)^{-1} kept by Sherman-Morrison after
  every sample (Appendix D).

``end="terminal"`` means the episode reached a terminal state (phi_T counts as 0, nothing is
bootstrapped); ``end="truncated"`` means a time limit cut it (the last step bootstraps from
phi_T). Arrays may have any memory layout and any real dtype (they are converted to
C-contiguous float64); rows are time steps. Every bad input raises ``ValueError`` with the
message of the Rust error, which names the trajectory and the step. The GIL is released while
the statistics are built and solved: the arrays must not be changed by another thread during
the call.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import ArrayLike

from . import _native

if TYPE_CHECKING:
    from typing_extensions import Self

__all__ = ["Critic", "RecursiveCritic", "Solution"]


def _array(name: str, value: ArrayLike, ndim: int) -> np.ndarray:
    """``value`` as a C-contiguous float64 array with ``ndim`` dimensions, or ``ValueError``."""
    try:
        x = np.asarray(value)
    except (TypeError, ValueError) as e:
        raise ValueError(f"{name} is not an array of real numbers: {e}") from e
    if x.dtype.kind not in "iuf":
        raise ValueError(f"{name} must hold real numbers, got dtype {x.dtype}")
    if x.ndim != ndim:
        raise ValueError(f"{name} must have {ndim} dimension(s), got shape {x.shape}")
    return np.ascontiguousarray(x, dtype=np.float64)


def _optional(name: str, value: ArrayLike | None) -> np.ndarray | None:
    return None if value is None else _array(name, value, 1)


def _shape(x: np.ndarray) -> str:
    return " x ".join(str(n) for n in x.shape) if x.ndim > 1 else f"{x.shape[0]} entries"


def _rows(name: str, x: np.ndarray, rows: int, what: str, t: int) -> None:
    """``x`` must have ``rows`` rows (``what``, e.g. "T + 1"), given the T rewards."""
    if x.shape[0] != rows:
        found = f"shape {_shape(x)}" if x.ndim > 1 else f"{x.shape[0]} entries"
        raise ValueError(
            f"{name} has {found}, but rewards has T = {t} entries (r_1 .. r_T), so {name} "
            f"must have {what} = {rows} {'rows' if x.ndim > 1 else 'entries'}"
        )


def _columns(name: str, x: np.ndarray, columns: int, what: str) -> None:
    if x.shape[1] != columns:
        raise ValueError(f"{name} has shape {_shape(x)}, but {what} is {columns}: it must have {columns} columns")


def _integer(name: str, value: object, low: int) -> int:
    if isinstance(value, np.ndarray) and value.shape == ():
        value = value.item()
    if isinstance(value, (bool, np.bool_)) or not isinstance(value, (int, np.integer)):
        raise ValueError(f"{name} must be an integer, got {value!r} ({type(value).__name__})")
    if value < low:
        raise ValueError(f"{name} must be at least {low}, got {value}")
    return int(value)


def _real(name: str, value: object) -> float:
    if isinstance(value, np.ndarray) and value.shape == ():
        value = value.item()
    if isinstance(value, (bool, np.bool_)) or not isinstance(value, (int, float, np.integer, np.floating)):
        raise ValueError(f"{name} must be a real number, got {value!r} ({type(value).__name__})")
    return float(value)


def _end(end: object) -> str:
    if not isinstance(end, str) or end not in ("terminal", "truncated"):
        raise ValueError(f'end must be "terminal" or "truncated", got {end!r}')
    return end


@dataclass(frozen=True)
class Solution:
    """A solved critic."""

    #: The weights w = (A + delta I)^{-1} b (for LSTD-Q(lambda): [v; eta], value weights first).
    w: np.ndarray
    #: The 1-norm condition number of A + delta I.
    condition: float
    #: A = sum_k A^k (q x q), without the regulariser delta I.
    A: np.ndarray
    #: b = sum_k b^k (q).
    b: np.ndarray
    #: Trajectories and samples (transitions) in the statistics.
    trajectories: int
    samples: int

    def split(self, state_dim: int) -> tuple[np.ndarray, np.ndarray]:
        """(v, eta) = (w[:p], w[p:]) for LSTD-Q(lambda) with p state features."""
        if not 0 <= state_dim <= len(self.w):
            raise ValueError(f"state_dim {state_dim} is outside [0, {len(self.w)}]")
        return self.w[:state_dim], self.w[state_dim:]


class _Trajectories:
    """Adding trajectories, the same for both forms of the critic."""

    def __init__(
        self, dim: int, *, gamma: float, lam: float, delta: float, restart: str, recursive: bool
    ) -> None:
        dim = _integer("dim (the feature dimension q)", dim, 1)
        gamma, lam, delta = _real("gamma", gamma), _real("lam", lam), _real("delta", delta)
        if not isinstance(restart, str):
            raise ValueError(f'restart must be "state" or "algorithm1", got {restart!r}')
        self._native = _native.NativeCritic(dim, gamma, lam, delta, restart, recursive)
        self.dim = dim
        self.gamma, self.lam, self.delta, self.restart = gamma, lam, delta, restart

    def add(
        self,
        features: ArrayLike,
        rewards: ArrayLike,
        *,
        rho: ArrayLike | None = None,
        start_weights: ArrayLike | None = None,
        end: str = "truncated",
    ) -> Self:
        """Adds one trajectory of off-policy LSTDQ(lambda) (Algorithm 1).

        Args:
            features: phi_0 .. phi_T, shape (T + 1, q).
            rewards: r_1 .. r_T, shape (T,).
            rho: rho_0 .. rho_T, shape (T + 1,) (T also accepted when terminal); default 1.
            start_weights: g_0 .. g_{T-1}, shape (T,); default g_0 = 1, g_t = 0 after.
            end: ``"truncated"`` or ``"terminal"``.

        The shapes are checked in this order, each error naming the array that does not fit:
        rewards define T; features must be (T + 1) x q; rho T + 1 (or T when terminal);
        start_weights T. A refused trajectory leaves the critic unchanged.
        """
        end = _end(end)
        r = _array("rewards", rewards, 1)
        t = r.shape[0]
        phi = _array("features", features, 2)
        _rows("features", phi, t + 1, "T + 1 (phi_0 .. phi_T)", t)
        _columns("features", phi, self.dim, "the critic's dimension q")
        rho_ = _optional("rho", rho)
        if rho_ is not None and not (
            rho_.shape[0] == t + 1 or (end == "terminal" and rho_.shape[0] == t)
        ):
            allowed = "T + 1 or T (terminal)" if end == "terminal" else "T + 1 (rho_0 .. rho_T)"
            _rows("rho", rho_, t + 1, allowed, t)
        g = _optional("start_weights", start_weights)
        if g is not None:
            _rows("start_weights", g, t, "T (g_0 .. g_{T-1})", t)
        self._native.add_q(phi, r, rho_, g, end)
        return self

    def add_advantage(
        self,
        state_features: ArrayLike,
        advantage_features: ArrayLike,
        rewards: ArrayLike,
        *,
        rho: ArrayLike | None = None,
        start_weights: ArrayLike | None = None,
        end: str = "truncated",
    ) -> Self:
        """Adds one trajectory of off-policy LSTD-Q(lambda) (section 2.4); q = p + m.

        Args:
            state_features: psi_0 .. psi_T, shape (T + 1, p).
            advantage_features: adv_0 .. adv_{T-1}, shape (T, m).
            rewards: r_1 .. r_T, shape (T,).
            rho: rho_0 .. rho_{T-1}, shape (T,); default 1.
            start_weights: g_0 .. g_{T-1}, shape (T,); default g_0 = 1.
            end: ``"truncated"`` or ``"terminal"``.

        The shapes are checked in this order, each error naming the array that does not fit:
        rewards define T; state_features must be (T + 1) x p; advantage_features T x m with
        p + m = q; rho and start_weights T. A refused trajectory leaves the critic unchanged.
        """
        end = _end(end)
        r = _array("rewards", rewards, 1)
        t = r.shape[0]
        psi = _array("state_features", state_features, 2)
        _rows("state_features", psi, t + 1, "T + 1 (psi_0 .. psi_T)", t)
        adv = _array("advantage_features", advantage_features, 2)
        _rows("advantage_features", adv, t, "T (adv_0 .. adv_{T-1})", t)
        p, m = psi.shape[1], adv.shape[1]
        if p + m != self.dim:
            raise ValueError(
                f"state_features has {p} columns (p) and advantage_features {m} (m), but "
                f"p + m must be the critic's dimension q = {self.dim}"
            )
        rho_ = _optional("rho", rho)
        if rho_ is not None:
            _rows("rho", rho_, t, "T (rho_0 .. rho_{T-1})", t)
        g = _optional("start_weights", start_weights)
        if g is not None:
            _rows("start_weights", g, t, "T (g_0 .. g_{T-1})", t)
        self._native.add_advantage(psi, adv, r, rho_, g, end)
        return self


class Critic(_Trajectories):
    """Batch off-policy LSTDQ(lambda) / LSTD-Q(lambda) of dimension q.

    Args:
        dim: the feature dimension q (for LSTD-Q(lambda), p + m).
        gamma: discount in [0, 1].
        lam: eligibility lambda in [0, 1].
        delta: regulariser delta >= 0 of Algorithm 1, line 13.
        restart: how start weights enter the trace, ``"state"`` (eq. 20) or ``"algorithm1"``.

    Example::

        critic = Critic(q, gamma=0.99, lam=0.9, delta=1e-6)
        critic.add(features, rewards, rho=rho, end="truncated")   # features: (T + 1) x q
        solution = critic.solve()                                 # solution.w, .A, .b
    """

    def __init__(
        self, dim: int, *, gamma: float, lam: float, delta: float = 1e-6, restart: str = "state"
    ) -> None:
        super().__init__(dim, gamma=gamma, lam=lam, delta=delta, restart=restart, recursive=False)

    def statistics(self) -> tuple[np.ndarray, np.ndarray]:
        """(A, b) of everything added so far; A excludes delta I."""
        a, b, _, _ = self._native.statistics()
        return a, b

    def solve(self, *, max_condition: float | None = None) -> Solution:
        """w = (A + delta I)^{-1} b by LU with partial pivoting.

        Raises ``ValueError`` when A + delta I is singular or its condition number exceeds
        ``max_condition`` (default 1e12). More trajectories may be added afterwards.
        """
        w, condition = self._native.solve(None if max_condition is None else float(max_condition))
        a, b, trajectories, samples = self._native.statistics()
        return Solution(w=w, condition=condition, A=a, b=b, trajectories=trajectories, samples=samples)


class RecursiveCritic(_Trajectories):
    """Off-policy LSTDQ(lambda) / LSTD-Q(lambda) with the inverse kept by Sherman-Morrison
    (Appendix D): B starts at delta I (delta > 0) and receives z_t d_t' sample by sample, so
    :meth:`weights` is available after every trajectory in O(q^2) per sample.

    The arguments are those of :class:`Critic`.
    """

    def __init__(
        self, dim: int, *, gamma: float, lam: float, delta: float, restart: str = "state"
    ) -> None:
        super().__init__(dim, gamma=gamma, lam=lam, delta=delta, restart=restart, recursive=True)

    def weights(self) -> np.ndarray:
        """w = B^{-1} b after the last sample."""
        return self._native.weights()

    def inverse(self) -> np.ndarray:
        """B^{-1} = (delta I + A)^{-1}, q x q."""
        return self._native.inverse()

    @property
    def b(self) -> np.ndarray:
        """The accumulated b."""
        return self._native.b()

    @property
    def updates(self) -> int:
        """Sherman-Morrison updates applied (one per sample)."""
        return self._native.counts()[1]
