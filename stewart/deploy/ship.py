"""Shipping trained rate estimators into the package (``stewart-ship``, a step of ``make reports``): each finished
run of a rate_gate study, its estimator copied into ``stewart/deploy/estimators/`` under its resolution, with
its provenance in its metadata: the run, the commit it was trained at, its data, its suite scores, and check
scores that the file itself reproduces (:func:`stewart.solvers.rate_scores.check_scores`)."""

from __future__ import annotations

import datetime as dt
from pathlib import Path

import mlflow

from stewart.core.kinematics import PlatformSpec
from stewart.core.rate_gate import RateGate
from stewart.deploy.shipped import shipped_path
from stewart.solvers.learned_filter import FILTER_ARTIFACT
from stewart.solvers.rate_scores import check_scores
from stewart.tracking.queries import study_runs

DATA_PARAMS = (
    "preset",
    "seed",
    "data.n_trajectories",
    "data.n_steps",
    "data.dt",
    "trajectory.name",
    "sensor.resolution_um",
    "sensor.noise_um",
)


def ship(study: str, folder: Path) -> list[Path]:
    """Every finished run of `study` in the current store, shipped into `folder`; the paths written. LookupError
    if the study has none."""
    runs = study_runs(study)
    if runs.empty:
        raise LookupError(f"no finished runs of study {study} in {mlflow.get_tracking_uri()}: run its sweep first")
    written = []
    for run_id in runs["run_id"]:
        run = mlflow.get_run(run_id)
        estimator = RateGate.read(
            Path(mlflow.artifacts.download_artifacts(run_id=run_id, artifact_path=FILTER_ARTIFACT))
        )
        resolution = float(run.data.params["sensor.resolution_um"])
        platform = PlatformSpec.from_config(estimator.meta["platform"])
        provenance = {
            "run_id": run_id,
            "git_commit": run.data.tags.get("git_commit"),
            "trained_at": dt.datetime.fromtimestamp(run.info.end_time / 1000, dt.UTC).isoformat(timespec="seconds"),
            "data": {k: run.data.params.get(k) for k in DATA_PARAMS},
            "metrics": {k: v for k, v in sorted(run.data.metrics.items()) if k.startswith("suite/")},
            "check": check_scores(platform, estimator, resolution),
            "resolution_um": resolution,
        }
        folder.mkdir(parents=True, exist_ok=True)
        written.append(estimator.save(shipped_path(resolution, folder), **provenance))
    return written
