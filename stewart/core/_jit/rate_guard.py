"""The guard's compiled step (:mod:`stewart.core.rate_guard`), run inside the rate estimator's own step after each
estimate: the short adaptive window's rate and acceleration at the newest pose, then the hold of each value that
has lain beyond its cap for `persist` samples in a row. In the step's one call, a stream pays the guard's
arithmetic, not a second call's unboxing and temporaries, which cost more than the estimate itself."""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

from stewart.core._jit.classical import fit_window
from stewart.core._jit.numba import fast_inline
from stewart.core._jit.ring import push


class GuardStep(NamedTuple):
    """The guard at sample interval `dt` s (no guard: no `windows`): the reference's windows (L,) increasing, their
    fits (L, P, W) and Vandermonde matrices (L, W, P) (:func:`stewart.core.classical.window_operators`), its
    start-up `startup` (W0 - 1, 2, W0 - 1) (row c - 1 the rate and acceleration weights over the first c poses,
    before the shortest window W0 fills: :func:`stewart.core.rate_gate_parts.startup_weights`), its `tolerances`
    (2, 6) and `caps` (2, 6), and `persist`."""

    dt: float
    windows: np.ndarray
    fits: np.ndarray
    vandermonde: np.ndarray
    startup: np.ndarray
    tolerances: np.ndarray
    caps: np.ndarray
    persist: int


class GuardState(NamedTuple):
    """What the guard updates: the ring `buffer` (6, 2·span) of its last `span` poses and `counters` (2,)
    (:func:`stewart.core._jit.ring.push`), and `runs` (2, 6) each value's samples in a row beyond its cap."""

    buffer: np.ndarray
    counters: np.ndarray
    runs: np.ndarray


@fast_inline
def fresh_guard_state(span):
    """A :class:`GuardState` of zeros, its ring `span` poses long."""
    return GuardState(np.zeros((6, 2 * span)), np.zeros(2, np.int64), np.zeros((2, 6), np.int64))


@fast_inline
def _newest_adaptive(column, newest, available, guard, c, coefficients, reference):
    """Adaptive windowing at `column`[newest] (1-D, `available` samples up to it): of the windows those fill, the
    longest whose fit, and every shorter one's, stays within ±tolerances[o, c] of its samples (the shortest
    where none does), for the rate (o = 0) and the acceleration (o = 1) each, into reference[:, c]."""
    within_rate, within_accel = True, True
    dt = guard.dt
    for i in range(guard.windows.shape[0]):
        n = guard.windows[i]
        if n > available:
            break
        top = fit_window(column, newest - n + 1, n, guard.fits[i], guard.vandermonde[i], coefficients)
        within_rate = within_rate and top <= guard.tolerances[0, c]
        within_accel = within_accel and top <= guard.tolerances[1, c]
        if within_rate or i == 0:
            reference[0, c] = coefficients[1] / dt
        if within_accel or i == 0:
            reference[1, c] = 2.0 * coefficients[2] / (dt * dt)
        if not (within_rate or within_accel):
            break  # no longer window can be chosen for either


@fast_inline
def _hold(row, reference, caps, persist, runs):
    """Each value of `row` (Q, C) that has lain beyond ±caps (Q, C) of `reference` (Q, C) for `persist` samples in
    a row or more, held at its cap, in place; runs (Q, C) each value's samples in a row beyond it, updated.
    Returns whether any value was held."""
    moved = False
    for q in range(row.shape[0]):
        for c in range(row.shape[1]):
            gap = row[q, c] - reference[q, c]
            if abs(gap) <= caps[q, c]:
                runs[q, c] = 0
                continue
            runs[q, c] += 1
            if runs[q, c] >= persist:
                row[q, c] = reference[q, c] + (caps[q, c] if gap > 0 else -caps[q, c])
                moved = True
    return moved


@fast_inline
def guard_step(pose, guard, state, row, coefficients, reference):
    """`pose` (6,) pushed into the guard's `state`, and the estimate at it, `row` (2, 6), held in place where the
    guard holds it; returns whether it did (False, and nothing pushed, without a guard). Scratch: coefficients
    (P,), reference (2, 6)."""
    if guard.windows.shape[0] == 0:
        return False
    count, newest = push(pose, state.buffer, state.counters)
    available = min(count, state.buffer.shape[1] // 2)
    for c in range(6):
        column = state.buffer[c]
        if available >= guard.windows[0]:
            _newest_adaptive(column, newest, available, guard, c, coefficients, reference)
            continue
        for o in range(2):
            total = 0.0
            for j in range(available):
                total += guard.startup[available - 1, o, j] * column[newest - available + 1 + j]
            reference[o, c] = total
    return _hold(row, reference, guard.caps, guard.persist, state.runs)
