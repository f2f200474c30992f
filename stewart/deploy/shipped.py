"""The rate estimators the package ships (``stewart/deploy/estimators/``): one a encoder resolution, each the
rate estimator after NR (:mod:`stewart.core.rate_gate`) that ``make reports`` trained from one commit
(sweeps/rate_gate.yaml) and ``stewart-ship`` copied here with its provenance in its metadata. ``stewart-fk``
gives their rates by default. Torch-free: the default path loads neither torch nor Lightning.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from stewart.core.rate_gate import RateGate
from stewart.core.sampling import DT_RTOL

ESTIMATORS = Path(__file__).parent / "estimators"
STEP_RTOL = 1e-3  # how close an encoder's step (µm), stated or read from the log, must be to a stated one
SERVED_UM = (0.5, 200.0)  # µm: the encoder steps the shipped estimators serve, each by its nearest in log-step


def shipped_path(resolution_um: float, folder: Path | None = None) -> Path:
    """Where the estimator for an encoder of `resolution_um` µm lives, in `folder` (default ESTIMATORS)."""
    return (folder or ESTIMATORS) / f"rate_gate_{resolution_um:g}um.npz"


def shipped_resolutions(folder: Path | None = None) -> list[float]:
    """The resolutions (µm) `folder` (default ESTIMATORS) has an estimator for, ascending."""
    found = (folder or ESTIMATORS).glob("rate_gate_*um.npz")
    return sorted(float(p.stem.removeprefix("rate_gate_").removesuffix("um")) for p in found)


def serving_resolution(resolution_um: float, covered: list[float]) -> float | None:
    """The shipped resolution (µm, of `covered`) that serves an encoder step of `resolution_um`: the nearest in
    log-step within SERVED_UM, None outside it or where nothing is shipped."""
    low, high = SERVED_UM
    if not covered or not low * (1 - STEP_RTOL) <= resolution_um <= high * (1 + STEP_RTOL):
        return None
    return min(covered, key=lambda r: abs(math.log(r / resolution_um)))


def shipped_estimator(resolution_um: float, dt: float, folder: Path | None = None) -> tuple[RateGate | None, str]:
    """The shipped estimator (in `folder`, default ESTIMATORS) for a log sampled every `dt` s from an encoder of
    `resolution_um` µm (:func:`serving_resolution`); or None and a sentence saying why none applies. A damaged
    file is a CorruptFileError naming it."""
    covered = shipped_resolutions(folder)
    serving = serving_resolution(resolution_um, covered)
    if serving is None:
        listed = ", ".join(f"{r:g}" for r in covered) or "none"
        return None, (
            f"no shipped rate estimator serves a {resolution_um:g} µm encoder (they serve"
            f" {SERVED_UM[0]:g}–{SERVED_UM[1]:g} µm; shipped: {listed} µm)"
        )
    estimator = RateGate.read(shipped_path(serving, folder))
    if not np.isclose(dt, estimator.dt, rtol=DT_RTOL, atol=0.0):
        return None, f"the log's time step is {dt:g} s, but the shipped rate estimator's is {estimator.dt:g} s"
    return estimator, ""
