"""Per-channel min-max normalisation onto [-1, 1] (eq. 3-7)."""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np


@dataclass(frozen=True, eq=False)
class Normaliser:
    """Per-channel min-max map of [minimum, maximum] onto [-1, 1] (eq. 3-7, MATLAB mapminmax).

    A channel that is constant in the fitting data maps to 0 and back to its value.
    """

    minimum: np.ndarray  # (C,)
    maximum: np.ndarray  # (C,)

    @property
    def _span(self) -> np.ndarray:
        return self.maximum - self.minimum

    @property
    def _gain(self) -> np.ndarray:
        """2 / span, and 0 for a constant channel."""
        span = self._span
        return np.divide(2.0, span, out=np.zeros_like(span), where=span > 0)

    def transform(self, x: np.ndarray) -> np.ndarray:
        """Physical (..., C) -> normalised (..., C)."""
        return (x - self.minimum) * self._gain - (self._span > 0)

    def inverse(self, y: np.ndarray) -> np.ndarray:
        """Normalised (..., C) -> physical (..., C)."""
        span = self._span
        return (y + (span > 0)) * (span / 2.0) + self.minimum

    def affine(self) -> tuple[np.ndarray, np.ndarray]:
        """(scale, shift) with transform(x) = x * scale + shift, for compiled code."""
        scale = self._gain
        return scale, -self.minimum * scale - (self._span > 0)

    def inverse_affine(self) -> tuple[np.ndarray, np.ndarray]:
        """(scale, shift) with inverse(y) = y * scale + shift."""
        span = self._span
        return span / 2.0, (span > 0) * (span / 2.0) + self.minimum

    def to_dict(self) -> dict[str, list[float]]:
        """Plain lists, for checkpoints and JSON."""
        return {"minimum": self.minimum.tolist(), "maximum": self.maximum.tolist()}

    @classmethod
    def from_dict(cls, state: Mapping[str, Any]) -> Normaliser:
        """Inverse of :meth:`to_dict`."""
        return cls(np.asarray(state["minimum"], dtype=np.float64), np.asarray(state["maximum"], dtype=np.float64))
