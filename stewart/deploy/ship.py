"""Shipping trained rate estimators into the package (``stewart-ship``, a step of ``make reports``): each finished
run of a rate_gate study, its estimator copied into ``stewart/deploy/estimators/`` under its resolution, with
its provenance in its metadata: the run, the commit it was trained at, its data, its suite scores, and check
scores that the file itself reproduces (:func:`stewart.solvers.rate_scores.check_scores`); and the classical
fallback's table (:mod:`stewart.deploy.classical`, :func:`build_classical`); the shipped estimators' guards
calibrated afresh (:func:`guard_shipped`)."""

from __future__ import annotations

import datetime as dt
from dataclasses import asdict
from pathlib import Path

import mlflow

from stewart.config.schemas import RunSpec
from stewart.core import channels
from stewart.core.kinematics import PlatformSpec
from stewart.core.provenance import git_state
from stewart.core.rate_gate import RateGate
from stewart.deploy.classical import FORMAT, STEPS_UM, SUITE
from stewart.deploy.shipped import shipped_path, shipped_resolutions
from stewart.solvers.bar import AFTER_WARMUP, BarFilter, tune_general_bar
from stewart.solvers.learned_filter import FILTER_ARTIFACT
from stewart.solvers.rate_scores import calibrated, check_scores, encoder_suite, nr_truth, suite_spec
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


def guard_shipped(folder: Path, first: int) -> list[Path]:
    """Each estimator shipped in `folder` with its guard calibrated afresh from step `first`
    (:func:`stewart.solvers.rate_scores.calibrated`), its check scores recomputed with it and the commit that
    calibrated it recorded; the paths rewritten. LookupError if `folder` ships none."""
    resolutions = shipped_resolutions(folder)
    if not resolutions:
        raise LookupError(f"no shipped rate estimators in {folder}: ship a study's runs first")
    commit = str(git_state())
    written = []
    for resolution in resolutions:
        path = shipped_path(resolution, folder)
        estimator = RateGate.read(path)
        platform = PlatformSpec.from_config(estimator.meta["platform"])
        estimator = calibrated(platform, estimator, resolution, first)
        provenance = {"check": check_scores(platform, estimator, resolution), "guard_commit": commit}
        written.append(estimator.save(path, **provenance))
    return written


def build_classical(spec: RunSpec, steps_um: tuple[float, ...] = STEPS_UM, trajectories: int | None = None) -> dict:
    """The table (a JSON-ready dict) for `spec`'s platform: at each step (µm), the noise (6,) NR's poses carry
    and each rate group's filter, tuned on the suite's validation trajectories (with `trajectories`, that many
    of each family)."""
    commit = str(git_state())  # the code that runs, before the minutes it takes
    suite = suite_spec(SUITE, trajectories)
    first = spec.eval.first_step(channels.RATE.start, suite.dt)
    entries = []
    for step in steps_um:
        at_step, sensor = encoder_suite(suite, step)
        sets = []
        for family in at_step.families:
            poses, truth = nr_truth(spec.platform, at_step, family, sensor, "validation")
            sets.append((poses, truth[..., channels.POSE], truth[..., channels.RATE.start :]))
        bar = tune_general_bar(suite.dt, sets, first)
        chosen = BarFilter(spec.platform, bar, AFTER_WARMUP).chosen
        rmse = {g: bar.choices[AFTER_WARMUP, g][c.part].validation_rmse for g, c in chosen.items()}  # geometric mean
        picks = {g: {**asdict(c), "rmse": rmse[g]} for g, c in chosen.items()}
        entries.append({"step_um": step, "noise": bar.noise.tolist(), "choices": picks})
    return {
        "format": FORMAT,
        "dt": suite.dt,
        "suite": SUITE,
        "families": list(suite.families),
        "validation_trajectories": suite.validation_trajectories,
        "from_step": first,
        "git_commit": commit,
        "built_at": dt.datetime.now(dt.UTC).isoformat(timespec="seconds"),
        "steps": entries,
    }
