"""Forward kinematics over a user's own log of leg lengths (the ``stewart-fk`` command's work).

The log's columns: :mod:`stewart.deploy.leg_log`. Without rates and accelerations in the log,
a causal estimator (``rates=savgol`` or ``backward``, conf/fk.yaml) gives a network them from the lengths (a
model trained through a sensor model gets its own sensor's estimates), and ``solver=newton`` its pose rates from
NR's poses (``pose_window``, ``pose_order``): NR + a causal cubic, the suite's classical bar. The output has,
for every row, ``t``, the 18 pose channels ``x``…``yaw_acc`` (SI units), and:

- ``residual``: max over legs of |IK(pose) − L| (m), the trust signal that needs no ground truth;
- ``converged``: whether Newton-Raphson converged there (empty for ``solver=learned``, which runs none);
- ``fallback``: the hybrid kept the learned estimate, NR having failed;
- ``out_of_stroke``: a measured length lies outside nominal_leg ± stroke (flagged, never clipped);
- ``skipped``: a row with a missing value, left out (``nan=skip``; ``nan=stop`` refuses the log).
"""

from __future__ import annotations

import numpy as np
import pandas as pd
from tqdm import tqdm

from stewart.config.schemas import FKSpec
from stewart.core import channels
from stewart.core.kinematics import PlatformSpec, inverse_kinematics, pose_rates
from stewart.core.sensors import EncoderSpec, SensorSpec, estimate_rates
from stewart.deploy.leg_log import ACCELS, LENGTHS, RATES, check_log
from stewart.solvers.hybrid import HybridFK
from stewart.solvers.learned import LearnedFK
from stewart.solvers.learned_filter import LearnedFilterFK
from stewart.solvers.newton import NewtonFK


def measured_leg_rates(
    spec: FKSpec, lengths: np.ndarray, dt: float, sensor: SensorSpec | None
) -> tuple[np.ndarray, np.ndarray]:
    """Causal L' and L'' (T, 6) of measured lengths: the model's own sensor estimator if it was trained through
    one, else conf/fk.yaml's."""
    if isinstance(sensor, EncoderSpec):
        return sensor.rates_of(lengths, dt)
    return estimate_rates(lengths, dt, spec.rates, spec.window, spec.order)


def solve_log(
    spec: FKSpec,
    log: pd.DataFrame,
    platform: PlatformSpec,
    learned: LearnedFK | None,
    filtered: LearnedFilterFK | None = None,
) -> pd.DataFrame:
    """FK at every row of a checked log: the output table of the module docstring. With `filtered`, NR gives
    the pose and the filter its rates from NR's poses, whatever `spec.solver` says."""
    kept, dt, has_rates = check_log(log, spec.nan)
    if filtered is not None:
        filtered.check_dt(dt, key="the log's time step (t)")
    lengths = log.loc[kept, LENGTHS].to_numpy(dtype=np.float64)
    if has_rates:
        rates, accels = (log.loc[kept, cols].to_numpy(dtype=np.float64) for cols in (RATES, ACCELS))
    elif filtered is None and spec.solver != "newton":  # NR's rates come from its poses, not from the lengths
        rates, accels = measured_leg_rates(spec, lengths, dt, learned.sensor if learned else None)
    n = len(lengths)
    converged: np.ndarray | None = None  # where NR ran: newton and hybrid
    fallback = np.zeros(n, dtype=bool)
    with tqdm(total=n, desc=f"stewart-fk {spec.solver}", unit="row", disable=n < 10_000) as bar:
        if filtered is not None:
            pose, ok = NewtonFK(platform).solve(lengths[None], progress=bar.update)
            converged, triple = ok[0], (pose[0], *(x[0] for x in filtered.filter.apply(pose)))
        elif spec.solver == "newton":
            pose, ok = NewtonFK(platform).solve(lengths[None], progress=bar.update)
            if has_rates:
                derived = pose_rates(platform, pose[0], rates, accels)
            else:
                derived = estimate_rates(pose[0], dt, spec.rates, spec.pose_window, spec.pose_order)
            converged, triple = ok[0], (pose[0], *derived)
        else:
            assert learned is not None
            given = (lengths, rates, accels) if learned.takes_rates else (lengths,)
            if spec.solver == "hybrid":
                result, ok = HybridFK(learned).solve(*(a[None] for a in given))
                converged, fallback = ok[0], ~ok[0]
            else:
                result = learned.predict(*(a[None] for a in given))
            triple = tuple(a[0] for a in result)
            bar.update(n)
    out = pd.DataFrame(np.nan, index=log.index, columns=["t", *channels.TARGET_NAMES])
    out["t"] = log["t"]
    out.loc[kept, list(channels.TARGET_NAMES)] = channels.join(*triple)
    out["residual"] = np.nan
    out.loc[kept, "residual"] = np.abs(inverse_kinematics(platform, triple[0]) - lengths).max(axis=1)
    out["converged"] = pd.array([pd.NA] * len(log), dtype="boolean")
    if converged is not None:
        out.loc[kept, "converged"] = converged
    out["fallback"] = False
    out.loc[kept, "fallback"] = fallback
    out["out_of_stroke"] = False
    out.loc[kept, "out_of_stroke"] = platform.check_stroke(lengths).any(axis=1)
    out["skipped"] = ~kept
    return out
