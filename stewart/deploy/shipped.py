"""The rate estimators the package ships (``stewart/deploy/estimators/``): one a encoder resolution, each the
rate estimator after NR (:mod:`stewart.core.rate_gate`) that ``make reports`` trained from one commit
(sweeps/rate_gate.yaml) and ``stewart-ship`` copied here with its provenance in its metadata. ``stewart-fk``
gives their rates by default. Torch-free: the default path loads neither torch nor Lightning.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from stewart.core.rate_gate import RateGate
from stewart.core.sampling import DT_RTOL

ESTIMATORS = Path(__file__).parent / "estimators"
STEP_RTOL = 1e-3  # how close an encoder's step (µm), stated or read from the log, must be to an estimator's own


def shipped_path(resolution_um: float, folder: Path | None = None) -> Path:
    """Where the estimator for an encoder of `resolution_um` µm lives, in `folder` (default ESTIMATORS)."""
    return (folder or ESTIMATORS) / f"rate_gate_{resolution_um:g}um.npz"


def shipped_resolutions(folder: Path | None = None) -> list[float]:
    """The resolutions (µm) `folder` (default ESTIMATORS) has an estimator for, ascending."""
    found = (folder or ESTIMATORS).glob("rate_gate_*um.npz")
    return sorted(float(p.stem.removeprefix("rate_gate_").removesuffix("um")) for p in found)


def shipped_estimator(resolution_um: float, dt: float, folder: Path | None = None) -> tuple[RateGate | None, str]:
    """The shipped estimator (in `folder`, default ESTIMATORS) for a log sampled every `dt` s from an encoder of
    `resolution_um` µm; or None and a sentence saying why none applies. A damaged file is a CorruptFileError
    naming it."""
    covered = shipped_resolutions(folder)
    match = [r for r in covered if np.isclose(r, resolution_um, rtol=STEP_RTOL, atol=0.0)]
    if not match:
        listed = ", ".join(f"{r:g}" for r in covered) or "none"
        return None, (
            f"no shipped rate estimator for a {resolution_um:g} µm encoder (shipped: {listed} µm; train one with"
            f" stewart-train experiment=rate_gate sensor.resolution_um={resolution_um:g}, then run=<its run>)"
        )
    estimator = RateGate.read(shipped_path(match[0], folder))
    if not np.isclose(dt, estimator.dt, rtol=DT_RTOL, atol=0.0):
        return None, f"the log's time step is {dt:g} s, but the shipped rate estimator's is {estimator.dt:g} s"
    return estimator, ""
