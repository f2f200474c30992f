"""Preparing a study (how, in :mod:`stewart.study`): its Optuna study checked against its sweep file, its grid's
points queued once, its MLflow parent run, and what becomes of a dead worker's trial."""

from __future__ import annotations

import json
import logging
from collections.abc import Callable, Mapping, Sequence
from dataclasses import asdict
from typing import Any

import mlflow
import optuna
from mlflow.entities import Param
from optuna.trial import FrozenTrial, TrialState

from stewart.config.compose import compose
from stewart.study.parent import space_params
from stewart.study.spec import (
    PARENT_RUN_ATTR,
    SweepSpec,
    distributions,
    first_point,
    overrides_of,
)
from stewart.study.storage import TRIAL_HEARTBEAT_S, open_storage
from stewart.tracking.spec import LoggerSpec
from stewart.tracking.store import database_lock, experiment_id, run_tags

log = logging.getLogger(__name__)


def check_space(study: optuna.Study, spec: SweepSpec) -> None:
    """ValueError if the study's trials drew a parameter from another space than the sweep file's now.

    Optuna fixes each parameter's distribution with the first trial, so a study
    cannot take, say, an extra seed: every new trial would fail.
    """
    expected = distributions(spec)
    for trial in study.get_trials(deepcopy=False):
        for key, dist in trial.distributions.items():
            if key in expected and dist != expected[key]:
                raise ValueError(
                    f"study {spec.study!r} drew {key!r} from {dist}, but the sweep file now says {expected[key]}:"
                    " a study's space is fixed by its first trial. Give the sweep a new study name, or delete the"
                    f" study (optuna delete-study --study-name {spec.study} --storage URL) to start it afresh."
                )


def prepare(spec: SweepSpec, storage: str, extra: Sequence[str], heartbeat_s: int = TRIAL_HEARTBEAT_S) -> optuna.Study:
    """Create or load the study once (before any worker starts), its MLflow parent run, and its queue.

    A trial's config is composed first, so a bad override or space key stops the sweep before it writes anything.
    """
    logger = study_logger(spec, extra)
    rdb = open_storage(storage, heartbeat_s, on_dead_worker(spec, extra))
    with database_lock(storage, f"prepare-{spec.study}"):  # hosts starting at once: one parent, each point once
        return _prepare(spec, rdb, logger)


def study_logger(spec: SweepSpec, extra: Sequence[str]) -> LoggerSpec:
    """The store of the study's runs, parent and trials alike: the logger of a trial's config (the sweep file's
    overrides, then the command line's), worked out here alone."""
    return LoggerSpec.from_config(compose(overrides_of(spec, first_point(spec), extra)).logger)


def _prepare(spec: SweepSpec, rdb: optuna.storages.RDBStorage, logger: LoggerSpec) -> optuna.Study:
    pruner = optuna.pruners.MedianPruner(n_warmup_steps=2) if spec.pruning else optuna.pruners.NopPruner()
    study = optuna.create_study(
        study_name=spec.study,
        storage=rdb,
        sampler=study_sampler(spec),
        pruner=pruner,
        direction=spec.direction,
        load_if_exists=True,
    )
    check_space(study, spec)
    if study.metric_names != [spec.metric]:
        study.set_metric_names([spec.metric])  # optuna-dashboard shows it instead of "Objective 0"
    if PARENT_RUN_ATTR not in study.user_attrs:
        experiment = experiment_id(logger)  # the store built first, under its lock
        client = mlflow.MlflowClient(logger.uri)
        parent = client.create_run(experiment, run_name=spec.study, tags={"study": spec.study, **run_tags("sweep")})
        client.log_text(parent.info.run_id, json.dumps(asdict(spec), indent=2), "sweep.json")
        client.log_batch(parent.info.run_id, params=[Param(k, v) for k, v in space_params(spec).items()])
        study.set_user_attr(PARENT_RUN_ATTR, parent.info.run_id)
    if spec.sampler == "grid":
        optuna.storages.fail_stale_trials(study)
        _queue_pending_points(study, spec)
    return study


def on_dead_worker(spec: SweepSpec, extra: Sequence[str]) -> Callable[[optuna.Study, FrozenTrial], None]:
    """The callback for a trial failed for its stale heartbeat: its MLflow run, left RUNNING, ends KILLED, and
    a grid point is queued again (a TPE study asks for a new trial anyway)."""

    def end_run(study: optuna.Study, trial: FrozenTrial) -> None:
        log.warning("[%s] trial %d: its worker died, the trial is FAIL", study.study_name, trial.number)
        logger = study_logger(spec, extra)
        client = mlflow.MlflowClient(logger.uri)
        query = f"tags.study = '{spec.study}' AND tags.trial = '{trial.number}' AND attributes.status = 'RUNNING'"
        for run in client.search_runs([experiment_id(logger)], query):
            client.set_terminated(run.info.run_id, "KILLED")
        if spec.sampler == "grid":
            study.enqueue_trial(trial.params or trial.system_attrs["fixed_params"])

    return end_run


def _queue_pending_points(study: optuna.Study, spec: SweepSpec) -> None:
    """Queue each grid point that no trial has completed, is running or is waiting for."""
    keep = (TrialState.COMPLETE, TrialState.PRUNED, TrialState.WAITING, TrialState.RUNNING)
    taken = {point_key(t.params or t.system_attrs.get("fixed_params", {})) for t in study.get_trials(states=keep)}
    for point in spec.grid():
        if point_key(point) not in taken:
            study.enqueue_trial(point)


def point_key(params: Mapping[str, Any]) -> str:
    return json.dumps(dict(params), sort_keys=True, default=str)


def study_sampler(spec: SweepSpec, seed: int = 0) -> optuna.samplers.BaseSampler:
    # grid trials come from the queue with fixed params; the sampler only matters for TPE
    if spec.sampler == "tpe":
        return optuna.samplers.TPESampler(seed=seed)
    return optuna.samplers.RandomSampler(seed=seed)
