"""One trial of a study: its config composed from the sweep and its point, trained as a child run of the
study's parent run (the trainer, and torch, load here, in the worker that runs it)."""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import mlflow
import optuna
from optuna.distributions import CategoricalDistribution, IntDistribution
from optuna_integration import PyTorchLightningPruningCallback

from stewart.config.compose import compose
from stewart.study.spec import TRIAL_RUN_ATTR, SweepSpec, distributions, overrides_of
from stewart.training.train import train


def _suggest(trial: optuna.Trial, spec: SweepSpec) -> dict[str, Any]:
    params: dict[str, Any] = {}
    for key, dist in distributions(spec).items():
        if isinstance(dist, CategoricalDistribution):
            params[key] = trial.suggest_categorical(key, dist.choices)
        elif isinstance(dist, IntDistribution):
            params[key] = trial.suggest_int(key, dist.low, dist.high, log=dist.log)
        else:
            params[key] = trial.suggest_float(key, dist.low, dist.high, log=dist.log)
    return params


def objective(trial: optuna.Trial, spec: SweepSpec, extra: Sequence[str], parent_run_id: str) -> float:
    """Compose the trial's config, train it as a child run of the study's parent run, return the metric."""
    params = _suggest(trial, spec)
    cfg = compose(overrides_of(spec, params, extra))
    callbacks = [PyTorchLightningPruningCallback(trial, monitor=spec.prune_monitor)] if spec.pruning else []
    tags = {"mlflow.parentRunId": parent_run_id, "study": spec.study, "trial": str(trial.number)}
    started: list[str] = []

    def note(run_id: str) -> None:  # as soon as its run opens: a trial that then fails, or is stopped, names it
        started.append(run_id)
        trial.set_user_attr(TRIAL_RUN_ATTR, run_id)

    try:
        trained = train(cfg, callbacks, tags, trial_name(spec, trial.number, params), on_start=note)
    except optuna.TrialPruned:
        if started:  # stopped on purpose, not failed: MLflow says so
            client = mlflow.MlflowClient()
            client.set_tag(started[0], "pruned", "true")
            client.set_terminated(started[0], "KILLED")
        raise
    if spec.metric not in trained.metrics:
        raise KeyError(f"metric {spec.metric!r} is not among the run's metrics: {sorted(trained.metrics)}")
    return trained.metrics[spec.metric]


def trial_name(spec: SweepSpec, number: int, params: dict[str, Any]) -> str:
    """A trial's run name: ``<study> #<trial>: <its params>`` (``ablation_loss #3: loss=D seed=1``)."""
    return f"{spec.study} #{number}: " + " ".join(f"{key}={value}" for key, value in params.items())
