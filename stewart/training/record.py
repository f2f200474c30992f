"""What a finished training leaves in its MLflow run: params, metrics, tables, figures, dataset and model."""

from __future__ import annotations

import json
import math
import tempfile
from pathlib import Path

import mlflow
import numpy as np
from mlflow.data.code_dataset_source import CodeDatasetSource
from mlflow.data.meta_dataset import MetaDataset
from omegaconf import DictConfig, OmegaConf

from stewart.config.schemas import RunSpec
from stewart.data.dataset import Dataset
from stewart.deploy.pyfunc import log_model
from stewart.model.checkpoints import load_checkpoint
from stewart.model.specs import own_fields
from stewart.tracking.datasets import log_input
from stewart.tracking.spec import LoggerSpec
from stewart.tracking.store import flatten, stored_config, ui_link
from stewart.training.evaluate import comparison_table, evaluate_split
from stewart.training.figures import save_figures
from stewart.training.fitting import Fitted


def log_dataset(dataset: Dataset) -> None:
    """Log the run's dataset as an MLflow input: its fingerprint (the cache key's hash), what generated it
    (platform, trajectory process, data config, seed) and its split sizes."""
    key = dataset.key
    source = CodeDatasetSource(tags={name: json.dumps(value, sort_keys=True) for name, value in key.items()})
    name = f"{dataset.process.name}-{dataset.spec.n_trajectories}x{dataset.spec.n_steps}-seed{dataset.seed}"
    sizes = {f"{split}_trajectories": str(len(indices)) for split, indices in dataset.splits.items()}
    log_input(MetaDataset(source, name=name, digest=dataset.fingerprint), context="training", tags=sizes)


def stored_run_config(logger: LoggerSpec, run_id: str) -> DictConfig:
    """The resolved config logged with run `run_id` at today's keys, as :class:`RunSpec` reads it: those it
    predates at their legacy values (:func:`stewart.tracking.store.stored_config`), its model group at its
    kind's own (:func:`stewart.model.specs.own_fields`)."""
    cfg = stored_config(logger, run_id)
    cfg.model = own_fields(cfg.model)
    return cfg


def run_params(cfg: DictConfig) -> dict[str, str]:
    """Every resolved config value as an MLflow param (``model.hidden_size``, …), but `resume`."""
    resolved = OmegaConf.to_container(cfg, resolve=True)
    if not isinstance(resolved, dict):
        raise TypeError(f"a run's config must be a mapping, got {type(resolved).__name__}")
    return flatten({k: v for k, v in resolved.items() if k != "resume"})


def median_epoch_time_s(run_id: str) -> float:
    """The median of the run's logged ``epoch_time_s`` (s); NaN for a run with no epochs."""
    epoch_times = [m.value for m in mlflow.MlflowClient().get_metric_history(run_id, "epoch_time_s")]
    return float(np.median(epoch_times)) if epoch_times else math.nan


def evaluate_and_log(spec: RunSpec, dataset: Dataset, fitted: Fitted, run_id: str) -> dict[str, float]:
    """Score the best checkpoint on test and validation, read through the run's sensor model with fixed noise;
    log the metrics, tables, figures, the dataset and the MLflow model; return the metrics."""
    best = load_checkpoint(fitted.best_checkpoint)
    evaluation = evaluate_split(best, dataset, "test", spec.eval, spec.sensor)
    validation = evaluate_split(best, dataset, "val", spec.eval, spec.sensor)
    metrics = {
        **evaluation.metrics,
        "val/best_loss": fitted.best_score,
        **{f"val/mse/{group}": value for group, value in validation.mse.items()},
        "test/epochs": float(fitted.epochs),
        "test/median_epoch_time_s": median_epoch_time_s(run_id),
    }
    mlflow.log_metrics({k: v for k, v in metrics.items() if math.isfinite(v)})
    log_dataset(dataset)
    log_model(fitted.best_checkpoint, best, dataset)
    with tempfile.TemporaryDirectory() as tmp:
        folder = Path(tmp)
        (folder / "metrics.json").write_text(json.dumps(metrics, indent=2, sort_keys=True))
        evaluation.table.to_csv(folder / "accuracy.csv")
        if spec.eval.figures:
            save_figures(folder, run_id, evaluation, spec.data.dt)
        mlflow.log_artifacts(str(folder))
    experiment = mlflow.get_run(run_id).info.experiment_id
    print(f"\nMLflow run {run_id} ({spec.logger.uri}); browse the runs at {ui_link(experiment)}")
    print(comparison_table(evaluation.table).to_string())
    return metrics
