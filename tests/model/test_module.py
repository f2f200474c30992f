"""The LightningModule: eq. 3-8's weighted loss, the burn-in left out of it, the learning-rate schedules."""

import math

import mlflow
import pytest
import torch

from stewart.config.schemas import RunSpec
from stewart.model.module import weighted_loss
from stewart.model.specs import LossSpec
from stewart.training.train import build, train
from tests.conftest import logged_runs, smoke


def test_learning_rate_drops_by_the_factor_at_the_configured_epoch(store):
    cfg = smoke(store, "optim.lr_decay_every=2", "optim.lr_decay=0.2")
    train(cfg)
    history = mlflow.MlflowClient().get_metric_history(logged_runs(cfg).iloc[-1].run_id, "lr")
    by_epoch = [m.value for m in sorted(history, key=lambda m: m.step)]
    assert by_epoch == pytest.approx([0.005, 0.005, 0.001, 0.001])


def test_cosine_schedule_anneals_from_lr_towards_zero_over_the_run(store):
    cfg = smoke(store, "optim.schedule=cosine", "optim.lr=0.01", "trainer.max_epochs=4")
    train(cfg)
    history = mlflow.MlflowClient().get_metric_history(logged_runs(cfg).iloc[-1].run_id, "lr")
    by_epoch = [m.value for m in sorted(history, key=lambda m: m.step)]
    assert by_epoch == pytest.approx([0.01 * (1 + math.cos(math.pi * k / 4)) / 2 for k in range(4)])


@pytest.mark.filterwarnings("ignore:You are trying to `self.log\\(\\)`")  # a loss outside a Trainer
def test_the_burn_in_steps_of_a_window_are_left_out_of_the_loss(store):
    _, model = build(RunSpec.from_config(smoke(store, "data.window=10", "data.burn_in=4")))
    inputs = torch.randn(3, 10, 18)
    with torch.no_grad():
        last = model(inputs)[:, 4:]
        assert float(model.training_step((inputs, last), 0)) == 0.0  # scored on the last 6 steps only
        assert float(model.training_step((inputs, model(inputs)[:, :6]), 0)) > 0.0
    assert train(smoke(store, "data.window=10", "data.burn_in=4")).metrics["test/rmse/x"] > 0


def test_loss_weights_combine_group_mses_as_eq_3_8():
    target = torch.zeros(2, 5, 18)
    prediction = torch.cat([torch.full((2, 5, 6), 1.0), torch.full((2, 5, 6), 2.0), torch.full((2, 5, 6), 3.0)], -1)
    parts = weighted_loss(prediction, target, LossSpec(name="B", pose=1.0, velocity=0.3, acceleration=0.05))
    assert float(parts["pose"]) == 1.0
    assert float(parts["velocity"]) == 4.0
    assert float(parts["acceleration"]) == 9.0
    assert float(parts["total"]) == pytest.approx(1.0 + 0.3 * 4 + 0.05 * 9)
