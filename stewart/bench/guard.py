"""The guard benchmark (``stewart-benchmark guard``): what the guard of a shipped rate estimator
(:mod:`stewart.core.rate_guard`) changes on the design and generalization suites' families, at steady state and
from 0.5 s, beside replacing each value beyond its cap by the guard's reference at once."""

from __future__ import annotations

from dataclasses import replace
from pathlib import Path

import numpy as np

from stewart.bench.table import Row
from stewart.config.schemas import RunSpec
from stewart.core import channels
from stewart.core.kinematics import PlatformSpec
from stewart.deploy.shipped import shipped_estimator
from stewart.solvers.rate_scores import SUITES, calibrated, encoder_suite, nr_part, steady_start, suite_spec

GROUPS = {"velocity": (0, channels.POSITION), "acceleration": (1, channels.POSITION)}
GROUPS |= {"attitude rate": (0, channels.ATTITUDE), "attitude acceleration": (1, channels.ATTITUDE)}


def guard_rows(run: RunSpec, resolution_um: float, trajectories: int, folder: Path | None = None) -> list[Row]:
    """Per family of SUITES and rate group: the bare estimator's RMSE over the guarded one's at steady state and
    from the rates' warm-up (above 1 the guard helps), the same for replacing each value beyond its cap by the
    reference at once, and the share
    of rows held; `trajectories` of each family scored. The estimator shipped in `folder` (default the package's)
    for `resolution_um` at the run's dt, its guard calibrated afresh if its file holds none."""
    estimator, reason = shipped_estimator(resolution_um, run.data.dt, folder)
    if estimator is None:
        raise ValueError(f"guard benchmark: {reason}")
    platform = PlatformSpec.from_config(estimator.meta["platform"])
    first = run.eval.first_step(channels.RATE.start, run.data.dt)
    if estimator.guard is None:
        estimator = calibrated(platform, estimator, resolution_um, first)
    bare, starts = replace(estimator, guard=None), {"steady": steady_start(run.data.dt), "from 0.5 s": first}
    rows = []
    for name in SUITES:
        suite, sensor = encoder_suite(suite_spec(name, trajectories), resolution_um)
        for family in suite.families:
            poses, exact = nr_part(platform, suite, family, sensor, "scored")
            exact = np.stack([exact[..., :6], exact[..., 6:]], axis=-2)
            plain = np.stack(bare.apply(poses), axis=-2)
            *held, flags = estimator.flagged(poses)
            reference = estimator.guard.reference(poses)
            swapped = np.where(np.abs(plain - reference) > estimator.guard.caps, reference, plain)
            errors = {what: x - exact for what, x in (("bare", plain), ("held", np.stack(held, -2)), ("swap", swapped))}
            for scoring, start in starts.items():
                share = f"rows held: {flags[:, start:].mean():.2%}"
                for group, cell in GROUPS.items():
                    rmse = {what: _rmse(error[:, start:], *cell) for what, error in errors.items()}
                    rows.append(
                        Row(
                            f"{name}/{family}, {scoring}, {group}",
                            "bare / guarded RMSE",
                            rmse["bare"] / rmse["held"],
                            f"replaced instead: {rmse['bare'] / rmse['swap']:.3g}; {share}",
                            "≥ 1",
                        )
                    )
    return rows


def _rmse(error: np.ndarray, quantity: int, dofs: slice) -> float:
    """RMSE pooled over `dofs` of one quantity (0 rate, 1 acceleration) of errors (N, T, 2, 6)."""
    return float(np.sqrt(np.mean(error[..., quantity, dofs] ** 2)))
