"""Forward kinematics over a user's own log of leg lengths (the ``stewart-fk`` command's work).

The log's columns: :mod:`stewart.deploy.leg_log`. Without rates and accelerations in the log,
a causal estimator (``rates=savgol`` or ``backward``, conf/fk.yaml) gives a network them from the lengths (a
model trained through a sensor model gets its own sensor's estimates), and NR its pose rates from its poses: the
rate estimator after NR that the package ships for the encoder's resolution (``pose_rates=estimator``, the
default), or a causal Savitzky-Golay fit (``pose_rates=savgol``: ``pose_window``, ``pose_order``, the suite's
classical bar). The output has,
for every row, ``t``, the 18 pose channels ``x``…``yaw_acc`` (SI units), and:

- ``residual``: max over legs of |IK(pose) − L| (m), the trust signal that needs no ground truth;
- ``converged``: whether Newton-Raphson converged there (empty for ``solver=learned``, which runs none);
- ``fallback``: the hybrid kept the learned estimate, NR having failed;
- ``warming_up``: NR's rates at this row came before their filter's window was full (the rate estimator's longest,
  or savgol's), counted from the log's start or its last skipped row, where the window and memory start again;
- ``guarded``: the rate estimator's guard held its rate or acceleration at this row within its caps of a short
  adaptive window (:mod:`stewart.core.rate_guard`): motion beyond what it was calibrated on;
- ``out_of_stroke``: a measured length lies outside nominal_leg ± stroke (flagged, never clipped);
- ``skipped``: a row with a missing value, left out (``nan=skip``; ``nan=stop`` refuses the log).
"""

from __future__ import annotations

import functools
from collections.abc import Callable
from typing import TYPE_CHECKING, Protocol

import numpy as np
import pandas as pd
from tqdm import tqdm

from stewart.config.schemas import FKSpec
from stewart.core import channels
from stewart.core.kinematics import PlatformSpec, inverse_kinematics, pose_rates
from stewart.core.sampling import DT_RTOL
from stewart.core.sensors import EncoderSpec, SensorSpec, estimate_rates
from stewart.deploy.leg_log import ACCELS, LENGTHS, RATES, check_log, segments
from stewart.solvers.newton import NewtonFK

if TYPE_CHECKING:
    from stewart.solvers.learned import LearnedFK


class PoseFilter(Protocol):
    """A causal filter of NR's poses: a window filter, the rate estimator after NR, or the pose LSTM."""

    dt: float

    def apply(self, poses: np.ndarray) -> tuple[np.ndarray, np.ndarray]: ...


def measured_leg_rates(
    spec: FKSpec, lengths: np.ndarray, dt: float, sensor: SensorSpec | None
) -> tuple[np.ndarray, np.ndarray]:
    """Causal L' and L'' (T, 6) of measured lengths: the model's own sensor estimator if it was trained through
    one, else conf/fk.yaml's."""
    if isinstance(sensor, EncoderSpec):
        return sensor.rates_of(lengths, dt)
    return estimate_rates(lengths, dt, spec.rates, spec.window, spec.order)


def filtered_rates(
    pose: np.ndarray, kept: np.ndarray, rates_of: Callable[[np.ndarray], tuple[np.ndarray, ...]], window: int
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Rate and acceleration (n, 6) of NR's poses (n, 6) of the `kept` rows (a mask over the log's rows),
    `rates_of` (sequences (1, T, 6) -> rate and acceleration (1, T, 6), and the rows a guard held (1, T) where it
    has one) run afresh on each run of consecutive rows, so that a skipped row restarts the window and the memory;
    which rows came before their run's window of `window` samples was full (n,), and which a guard held (n,)."""
    rate, accel = np.empty_like(pose), np.empty_like(pose)
    warming, held = np.zeros(len(pose), dtype=bool), np.zeros(len(pose), dtype=bool)
    for part in segments(kept):
        rate[part], accel[part], *guard = (x[0] for x in rates_of(pose[None, part]))
        warming[part] = np.arange(part.stop - part.start) < window - 1
        held[part] = guard[0] if guard else False
    return rate, accel, warming, held


def solve_log(
    spec: FKSpec,
    log: pd.DataFrame,
    platform: PlatformSpec,
    learned: LearnedFK | None = None,
    pose_filter: PoseFilter | None = None,
) -> pd.DataFrame:
    """FK at every row of a checked log: the output table of the module docstring. With `pose_filter`, NR gives
    the pose and the filter its rates from NR's poses, whatever `spec.solver` says (its `dt` must be the log's);
    without it or a `learned` model, NR's rates come from savgol over its poses, or from the log's leg rates."""
    kept, dt, has_rates = check_log(log, spec.nan)
    if pose_filter is not None and not np.isclose(dt, pose_filter.dt, rtol=DT_RTOL, atol=0.0):
        fitted = f"the filter was fitted at {pose_filter.dt:g} s"
        raise ValueError(f"the log's time step (t)={dt:g} s, but {fitted}: refit it at this rate")
    lengths = log.loc[kept, LENGTHS].to_numpy(dtype=np.float64)
    if has_rates:
        rates, accels = (log.loc[kept, cols].to_numpy(dtype=np.float64) for cols in (RATES, ACCELS))
    elif learned is not None:  # NR's rates come from its poses, not from the lengths
        rates, accels = measured_leg_rates(spec, lengths, dt, learned.sensor)
    n = len(lengths)
    converged: np.ndarray | None = None  # where NR ran: newton and hybrid
    fallback = np.zeros(n, dtype=bool)
    warming, held = np.zeros(n, dtype=bool), np.zeros(n, dtype=bool)
    with tqdm(total=n, desc=f"stewart-fk {spec.solver}", unit="row", disable=n < 10_000) as bar:
        if learned is None:
            pose, ok = NewtonFK(platform).solve(lengths[None], progress=bar.update)
            converged, pose = ok[0], pose[0]
            if pose_filter is not None:
                window = pose_filter.window or 1  # a filter with no window (the pose LSTM) warms up from its first pose
                rates_of = getattr(pose_filter, "flagged", pose_filter.apply)  # the rate estimator's, with its guard
                *derived, warming, held = filtered_rates(pose, kept, rates_of, window)
            elif has_rates:
                derived = pose_rates(platform, pose, rates, accels)
            else:
                savgol = functools.partial(
                    estimate_rates, dt=dt, rates=spec.rates, window=spec.pose_window, order=spec.pose_order
                )
                *derived, warming, _ = filtered_rates(pose, kept, savgol, spec.pose_window)
            triple = (pose, *derived)
        else:
            from stewart.solvers.hybrid import HybridFK  # here: the default path, NR alone, loads no torch

            given = (lengths, rates, accels) if learned.takes_rates else (lengths,)
            if spec.solver in ("hybrid", "auto"):
                result, ok = HybridFK(learned).solve(*(a[None] for a in given))
                converged, fallback = ok[0], ~ok[0]
            else:
                result = learned.predict(*(a[None] for a in given))
            triple = tuple(a[0] for a in result)
            bar.update(n)
    flags = {"fallback": fallback, "warming_up": warming, "guarded": held}
    return output_table(log, kept, platform, triple, converged, flags)


def output_table(
    log: pd.DataFrame,
    kept: np.ndarray,
    platform: PlatformSpec,
    motion: tuple[np.ndarray, ...],
    converged: np.ndarray | None,
    flags: dict[str, np.ndarray],
) -> pd.DataFrame:
    """The output table of the module docstring: at each `kept` row of `log`, the pose, rate and acceleration
    `motion` (3 × (n, 6)), the IK residual, where NR `converged` (None: NR did not run) and each of `flags`
    (fallback, warming_up, guarded: (n,) bool); the other rows NaN and flagged skipped."""
    lengths = log.loc[kept, LENGTHS].to_numpy(dtype=np.float64)
    out = pd.DataFrame(np.nan, index=log.index, columns=["t", *channels.TARGET_NAMES])
    out["t"] = log["t"]
    out.loc[kept, list(channels.TARGET_NAMES)] = channels.join(*motion)
    out["residual"] = np.nan
    out.loc[kept, "residual"] = np.abs(inverse_kinematics(platform, motion[0]) - lengths).max(axis=1)
    out["converged"] = pd.array([pd.NA] * len(log), dtype="boolean")
    if converged is not None:
        out.loc[kept, "converged"] = converged
    for name, flag in flags.items():
        out[name] = False
        out.loc[kept, name] = flag
    out["out_of_stroke"] = False
    out.loc[kept, "out_of_stroke"] = platform.check_stroke(lengths).any(axis=1)
    out["skipped"] = ~kept
    return out
