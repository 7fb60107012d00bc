"""The agents' feature maps on numpy arrays, for code outside an agent that must see the same
features: a peer library's learner in a benchmark, or an analysis of a learned policy.

>>> import numpy as np
>>> phi = FeatureMap("linear", low=[-1.0, 0.0], high=[1.0, 2.0])
>>> phi.dim
3
>>> phi(np.array([0.0, 2.0])).tolist()
[1.0, 0.0, 1.0]
"""

from __future__ import annotations

from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from . import _native
from .agents import _features_spec

__all__ = ["FeatureMap"]


class FeatureMap:
    """A map of ``docs/agents.md`` ("Feature maps") over the finite box [``low``, ``high``]:
    ``"linear"``, ``"fourier"``, ``"rbf"`` or ``"tiles"``, or a dict with ``name`` and its
    parameters, as an agent's ``features`` argument."""

    def __init__(self, features: str | dict[str, Any], low: ArrayLike, high: ArrayLike) -> None:
        self.features = _features_spec(features)
        low = np.asarray(low, dtype=np.float64).ravel()
        high = np.asarray(high, dtype=np.float64).ravel()
        self.low, self.high = low, high
        self._native = _native.NativeFeatures(self.features, low.tolist(), high.tolist())

    @property
    def dim(self) -> int:
        """The number of features."""
        return int(self._native.dim)

    @property
    def input_dim(self) -> int:
        """The length of an observation."""
        return int(self._native.input_dim)

    def __call__(self, observation: ArrayLike) -> np.ndarray:
        """The features of one observation (a vector) or of N (an N x ``input_dim`` array)."""
        x = np.asarray(observation, dtype=np.float64)
        if x.ndim == 2:
            return self._native.encode_batch(np.ascontiguousarray(x))
        return self._native.encode(x)

    def __repr__(self) -> str:
        return f"FeatureMap({self.features!r}, low={self.low.tolist()}, high={self.high.tolist()})"
