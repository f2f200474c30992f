"""The guard of the rate estimator after NR (docs/evaluation.md, "The guard"): where the estimator's rate or
acceleration departs from what a short adaptive window reads in the poses by more than the motion it was
calibrated on ever showed, for GUARD_PERSIST samples in a row, the estimate is pulled back to that distance, and
the row is flagged.

The reference is adaptive windowing (:func:`stewart.core.classical.adaptive_rates`) over short windows only
(GUARD_WINDOWS): it follows a quick move within a few samples, where every member of the bank, a window of 11
samples or more fitted to smooth families, lags. Its cap per DOF and quantity is a high quantile of
|estimator − reference| on the calibration motion, so on motion like that the guard almost never acts. Holding
the estimate at the cap, rather than replacing it by the reference, keeps what the estimator knows beyond the
reference's noise (``stewart-benchmark guard`` measures both). Waiting GUARD_PERSIST samples keeps a coarse
encoder's single-sample outliers of the reference from being taken for a quick move.

The guard runs inside the estimator's compiled step (:mod:`stewart.core._jit.rate_guard`), after each estimate.
A sample's reference reads its last GUARD_SPAN poses at most, so a stream carries no more than that and each
value's run beyond its cap, and a stream agrees with a batch.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property

import numpy as np

from stewart.core._jit import rate_guard as jit
from stewart.core.classical import adaptive_rates, window_fits, window_operators
from stewart.core.rate_gate_parts import startup_weights

GUARD_ORDER = 3  # the reference's polynomial degree: the classical fallback's adaptive windowing at every step
GUARD_WINDOWS = (5, 7, 10, 14, 20, 28, 40, 56)  # samples: short only, since the guard acts in quick motion
GUARD_SPAN = GUARD_WINDOWS[-1]
GUARD_TOLERANCES = (3.0, 4.0)  # × NR's pose noise, for rates then accelerations: the fallback's choice too
GUARD_QUANTILE = 0.9999  # of |estimator - reference| on the calibration motion: the cap
# samples in a row beyond its cap before a value is held: at a coarse step the reference's own outliers are
# single samples where a quick move's lag lasts; measured by stewart-benchmark guard at 1, 10 and 100 µm
GUARD_PERSIST = 3


@dataclass(frozen=True, eq=False)
class Guard:
    """The guard of an estimator sampled every `dt` s: NR's pose noise `noise` (6,) (m, rad) the reference's
    tolerances are multiples of, and `caps` (2, 6) the largest distance from the reference its rate and
    acceleration may keep (m/s, rad/s; m/s², rad/s²): the `quantile` of that distance on its calibration; a value
    is held once it has lain beyond its cap for `persist` samples in a row."""

    dt: float
    noise: np.ndarray
    caps: np.ndarray
    quantile: float = GUARD_QUANTILE
    persist: int = GUARD_PERSIST

    def __post_init__(self) -> None:
        if self.noise.shape != (6,) or not np.all(self.noise > 0):
            raise ValueError(f"guard: noise must be (6,) and positive, got shape {self.noise.shape}")
        if self.caps.shape != (2, 6) or not np.all(self.caps >= 0):
            raise ValueError(f"guard: caps must be (2, 6) and non-negative, got shape {self.caps.shape}")
        if self.persist < 1:
            raise ValueError(f"guard: persist must be at least 1 sample, got {self.persist}")

    def reference(self, poses: np.ndarray) -> np.ndarray:
        """The short adaptive window's rate and acceleration (…, T, 2, 6) of pose sequences (…, T, 6), each
        from its first pose."""
        fits = window_fits(poses, self.dt, GUARD_ORDER, GUARD_WINDOWS)
        rate, _ = adaptive_rates(fits, self.tolerances[0])
        _, accel = adaptive_rates(fits, self.tolerances[1])
        return np.stack([rate, accel], axis=-2)

    @cached_property
    def tolerances(self) -> np.ndarray:
        """The reference's tolerances (2, 6) (m, rad): for the rate, then the acceleration."""
        return np.outer(GUARD_TOLERANCES, self.noise)

    @cached_property
    def step(self) -> jit.GuardStep:
        """What the estimator's compiled step reads of the guard (:func:`stewart.core._jit.rate_guard.guard_step`):
        the reference's window operators, its start-up (causal SG's, as :meth:`reference` begins) and the caps."""
        windows, fits, vandermonde = window_operators(GUARD_ORDER, GUARD_WINDOWS)
        startup = startup_weights(GUARD_WINDOWS[0] - 1, self.dt, GUARD_ORDER)
        return jit.GuardStep(self.dt, windows, fits, vandermonde, startup, self.tolerances, self.caps, self.persist)

    def to_meta(self) -> dict[str, object]:
        """What an estimator's file keeps of its guard (JSON-ready)."""
        return {
            "noise": self.noise.tolist(),
            "caps": self.caps.tolist(),
            "quantile": self.quantile,
            "persist": self.persist,
        }

    @classmethod
    def from_meta(cls, dt: float, meta: dict) -> Guard:
        """What :meth:`to_meta` wrote, at `dt` s a sample (one that names no `persist`, as the first did, holds at
        once); ValueError naming what is misshapen."""
        noise, caps = np.asarray(meta["noise"], dtype=np.float64), np.asarray(meta["caps"], dtype=np.float64)
        persist = int(meta.get("persist", 1))  # a guard written before it waited held at once
        return cls(float(dt), noise, caps, float(meta["quantile"]), persist)


def guard_caps(gap: np.ndarray, quantile: float = GUARD_QUANTILE) -> np.ndarray:
    """The caps (2, 6): per quantity and DOF, the `quantile` of |estimator − reference| over gaps (…, 2, 6)."""
    return np.quantile(np.abs(gap).reshape(-1, 2, 6), quantile, axis=0)


def guard_constants(guard: Guard | None) -> jit.GuardStep:
    """What the estimator's compiled step reads of `guard`; with none, a guard of no windows, which never acts."""
    if guard is not None:
        return guard.step
    coefficients = GUARD_ORDER + 1
    empty = np.zeros((0, coefficients, 1)), np.zeros((0, 1, coefficients)), np.zeros((0, 2, 0))
    return jit.GuardStep(0.0, np.zeros(0, np.int64), *empty, np.zeros((2, 6)), np.zeros((2, 6)), 1)


def fresh_guard_state(guard: Guard | None) -> jit.GuardState:
    """The compiled guard's state before the first pose: a ring of GUARD_SPAN poses (none without a guard)."""
    return jit.fresh_guard_state(0 if guard is None else GUARD_SPAN)
