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
    try:
        metrics = train(cfg, callbacks=callbacks, tags=tags, name=trial_name(spec, trial.number, params))
    except optuna.TrialPruned:
        if (run_id := _trial_run(trial, spec)) is not None:  # stopped on purpose, not failed: MLflow says so
            client = mlflow.MlflowClient()
            client.set_tag(run_id, "pruned", "true")
            client.set_terminated(run_id, "KILLED")
        raise
    finally:
        if (run_id := _trial_run(trial, spec)) is not None:
            trial.set_user_attr(TRIAL_RUN_ATTR, run_id)
    if spec.metric not in metrics:
        raise KeyError(f"metric {spec.metric!r} is not among the run's metrics: {sorted(metrics)}")
    return metrics[spec.metric]


def trial_name(spec: SweepSpec, number: int, params: dict[str, Any]) -> str:
    """A trial's run name: ``<study> #<trial>: <its params>`` (``ablation_loss #3: loss=D seed=1``)."""
    return f"{spec.study} #{number}: " + " ".join(f"{key}={value}" for key, value in params.items())


def _trial_run(trial: optuna.Trial, spec: SweepSpec) -> str | None:
    """The MLflow run of `trial`, if its training got as far as starting one."""
    last = mlflow.last_active_run()
    if last is None or (last.data.tags.get("study"), last.data.tags.get("trial")) != (spec.study, str(trial.number)):
        return None
    return last.info.run_id
