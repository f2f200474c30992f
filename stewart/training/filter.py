"""Fitting a causal filter after NR (``stewart-train model=fir``) into an MLflow run, like every model.

The training inputs are NR's poses of the training split's lengths as the run's `sensor` reads them, NR
started from each trajectory's true first pose; the targets are the exact pose rates and accelerations. The
FIR is fitted in closed form (:func:`stewart.core.window_filter.fit_fir`). It is scored on the test split (fixed
noise) beside NR + a causal Savitzky-Golay filter whose order and window are tuned on the validation split:
the classical bar it must clear.
"""

from __future__ import annotations

import json
import tempfile
from collections.abc import Mapping
from pathlib import Path

import mlflow
import numpy as np
from omegaconf import DictConfig, OmegaConf

from stewart.config.schemas import RunSpec
from stewart.core import channels
from stewart.core.metrics import accuracy_table, flat_metrics, group_mse
from stewart.core.window_filter import fit_fir
from stewart.data.dataset import Dataset, build_dataset
from stewart.solvers.learned_filter import FILTER_ARTIFACT, LearnedFilterFK
from stewart.solvers.newton import FilteredNewtonFK, NewtonFK
from stewart.tracking.runs import tracked_run
from stewart.tracking.store import run_tags, ui_link
from stewart.training.evaluate import FILTER_ORDERS, FILTER_WINDOWS
from stewart.training.record import run_params

# Rate groups whose RMSE after the warm-up the run reports against NR + SG (pooled over their three channels).
RATE_GROUPS = {
    "velocity": ("vx", "vy", "vz"),
    "acceleration": ("ax", "ay", "az"),
    "attitude_rate": ("roll_rate", "pitch_rate", "yaw_rate"),
    "attitude_acceleration": ("roll_acc", "pitch_acc", "yaw_acc"),
}


def nr_poses(spec: RunSpec, dataset: Dataset, split: str, epoch: int | None) -> tuple[np.ndarray, np.ndarray]:
    """NR's poses (N, T, 6) of a split's lengths read through the run's sensor (the noise of `epoch`, or the
    fixed noise with None), from the true first poses; and the exact targets (N, T, 18)."""
    inputs, truth = dataset.read(dataset.splits[split], spec.sensor, epoch)
    start = truth[:, 0, channels.POSE]
    return NewtonFK(spec.platform, initial_pose=start).poses(inputs[..., channels.POSE]), truth


def pooled_after_warmup(table: Mapping[str, float]) -> dict[str, float]:
    """RMSE after the warm-up of each rate group, pooled over its channels (root mean square), table units."""
    return {group: float(np.sqrt(np.mean([table[c] ** 2 for c in names]))) for group, names in RATE_GROUPS.items()}


def train_filter(cfg: DictConfig, tags: Mapping[str, str] | None = None) -> dict[str, float]:
    """Fit the run's filter, score it and NR + tuned SG on the test split, log both to one MLflow run; return the
    test metrics (``test/…`` the filter's, ``test/savgol/…`` the SG bar's, ``test/savgol_over_filter/<group>``)."""
    spec = RunSpec.from_config(cfg)
    if spec.model.window > spec.data.n_steps:
        raise ValueError(
            f"model.window ({spec.model.window}) is longer than the data (data.n_steps={spec.data.n_steps})"
        )
    dataset = build_dataset(spec.platform, spec.trajectory, spec.data, spec.seed)
    with tracked_run(spec.logger, params=run_params(cfg), tags=run_tags(spec.preset) | dict(tags or {})) as run:
        mlflow.log_text(OmegaConf.to_yaml(cfg, resolve=True), "config.yaml")
        val_poses, val_truth = nr_poses(spec, dataset, "val", epoch=None)
        skip = spec.eval.first_step(channels.RATE.start, spec.data.dt)
        savgol = FilteredNewtonFK.tuned_on_poses(
            spec.platform, spec.data.dt, val_poses, val_truth, FILTER_WINDOWS, FILTER_ORDERS, skip
        )
        poses, truth = nr_poses(spec, dataset, "train", epoch=0)
        rates, accels = truth[..., channels.RATE], truth[..., channels.ACCELERATION]
        fallback = (savgol.window, savgol.order)  # the tuned SG stands in until the window is full
        fir = fit_fir(poses, rates, accels, spec.model.window, spec.data.dt, fallback)
        estimator = LearnedFilterFK(spec.platform, fir)
        test_poses, test_truth = nr_poses(spec, dataset, "test", epoch=None)
        predictions = {
            "test": channels.join(test_poses, *fir.apply(test_poses)),
            "test/savgol": channels.join(test_poses, *savgol.rates_of(test_poses)),
        }
        metrics: dict[str, float] = {}
        pooled = {}
        for prefix, prediction in predictions.items():
            table = accuracy_table(test_truth, prediction, spec.data.dt, spec.eval)
            metrics |= flat_metrics(table, group_mse(test_truth, prediction), prefix)
            pooled[prefix] = pooled_after_warmup(table["rmse_after_warmup"])
        metrics |= {f"test/savgol_over_filter/{g}": pooled["test/savgol"][g] / pooled["test"][g] for g in RATE_GROUPS}
        metrics |= {"test/savgol/window": float(savgol.window), "test/savgol/order": float(savgol.order)}
        mlflow.log_metrics(metrics)
        with tempfile.TemporaryDirectory() as tmp:
            estimator.save(Path(tmp) / Path(FILTER_ARTIFACT).name)
            mlflow.log_artifact(str(Path(tmp) / Path(FILTER_ARTIFACT).name), str(Path(FILTER_ARTIFACT).parent))
            (Path(tmp) / "metrics.json").write_text(json.dumps(metrics, indent=2, sort_keys=True))
            mlflow.log_artifact(str(Path(tmp) / "metrics.json"))
        print(
            f"\nMLflow run {run.info.run_id} ({spec.logger.uri}); browse the runs at {ui_link(run.info.experiment_id)}"
        )
        for group in RATE_GROUPS:
            print(f"{group}: NR + tuned SG / NR + filter = {metrics[f'test/savgol_over_filter/{group}']:.3g}")
        return metrics
