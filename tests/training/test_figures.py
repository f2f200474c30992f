"""Figures 5-7 of a run: the loss curve from its metric history, and predicted against true channels."""

import mlflow
import numpy as np

from stewart.core.channels import POSE
from stewart.training.figures import loss_curve, prediction_panels
from tests.conftest import copy_of


def test_the_loss_curve_draws_a_runs_training_and_validation_history(tmp_path, blank_store):
    mlflow.set_tracking_uri(copy_of(blank_store, tmp_path / "m.db"))
    with mlflow.start_run() as run:
        for step in range(5):
            mlflow.log_metrics({"train/loss": 1.0 / (step + 1), "val/loss": 2.0 / (step + 1)}, step=step)
    loss_curve(run.info.run_id, tmp_path / "loss.png")
    assert (tmp_path / "loss.png").read_bytes()[:4] == b"\x89PNG"


def test_prediction_panels_draw_one_panel_a_channel(tmp_path):
    t = np.linspace(0, 1, 50)[:, None]
    truth = np.sin(t * np.arange(1, 19))
    prediction_panels(truth, truth + 0.01, 0.02, range(POSE.start, POSE.stop), "pose", "MLP", tmp_path / "a.png")
    prediction_panels(truth, truth + 0.01, 0.02, range(18), "all", "MLP", tmp_path / "b.png")
    small, large = (tmp_path / "a.png").stat().st_size, (tmp_path / "b.png").stat().st_size
    assert 10_000 < small < large  # six panels, then eighteen
