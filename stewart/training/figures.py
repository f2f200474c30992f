"""The paper's Figures 5-7 for a run: loss curve, and predicted vs true pose, velocity and acceleration."""

from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING

import matplotlib.pyplot as plt
import mlflow
import numpy as np

from stewart.core.channels import ACCELERATION, POSE, RATE, TARGET_NAMES
from stewart.core.metrics import TABLE_UNITS, to_table_units
from stewart.core.plots import save_figure

if TYPE_CHECKING:
    from stewart.training.evaluate import Evaluation


def loss_curve(run_id: str, path: Path) -> None:
    """Fig. 5: training and validation loss (eq. 3-8, normalised) against the training iteration."""
    client = mlflow.MlflowClient()
    fig, ax = plt.subplots(figsize=(7, 4))
    for key, label in (("train/loss", "training"), ("val/loss", "validation")):
        history = sorted(client.get_metric_history(run_id, key), key=lambda m: m.step)
        if history:
            ax.plot([m.step for m in history], [m.value for m in history], marker=".", label=label)
    ax.set(xlabel="iteration", ylabel="weighted MSE (normalised)", yscale="log", title="Loss (Fig. 5)")
    ax.legend()
    ax.grid(True, which="both", alpha=0.3)
    fig.tight_layout()
    save_figure(fig, path, dpi=120)


def prediction_panels(
    truth: np.ndarray, prediction: np.ndarray, dt: float, channels: range, title: str, label: str, path: Path
) -> None:
    """True vs predicted time series of one trajectory (T, 18) SI, one panel a channel, in table units.

    `label` names the predictor in the legend (the model kind, say).
    """
    t = np.arange(len(truth)) * dt
    y, y_hat = to_table_units(truth), to_table_units(prediction)
    columns = 3
    rows = -(-len(channels) // columns)
    fig, axes = plt.subplots(rows, columns, figsize=(12, 2.6 * rows), sharex=True, squeeze=False)
    for ax, c in zip(axes.flat, channels, strict=False):
        ax.plot(t, y[:, c], label="true", linewidth=1.5)
        ax.plot(t, y_hat[:, c], label=label, linewidth=1.0, linestyle="--")
        ax.set_title(f"{TARGET_NAMES[c]} ({TABLE_UNITS[c]})", fontsize=10)
        ax.grid(True, alpha=0.3)
    for ax in axes[-1]:
        ax.set_xlabel("t (s)")
    axes.flat[0].legend(fontsize=8)
    fig.suptitle(title)
    fig.tight_layout()
    save_figure(fig, path)


def save_figures(folder: Path, run_id: str, evaluation: Evaluation, dt: float) -> list[Path]:
    """Write loss_curve.png, pose.png and velocity_acceleration.png into `folder`."""
    k = evaluation.figure_trajectory
    truth, prediction = evaluation.truth[k], evaluation.prediction[k]
    paths = [folder / "loss_curve.png", folder / "pose.png", folder / "velocity_acceleration.png"]
    label = evaluation.model_kind
    loss_curve(run_id, paths[0])
    pose = range(POSE.start, POSE.stop)
    rates = range(RATE.start, ACCELERATION.stop)
    prediction_panels(truth, prediction, dt, pose, f"Pose, test trajectory {k} (Fig. 6)", label, paths[1])
    title = f"Velocity and acceleration, test trajectory {k} (Fig. 7)"
    prediction_panels(truth, prediction, dt, rates, title, label, paths[2])
    return paths
