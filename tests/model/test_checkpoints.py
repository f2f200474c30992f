"""Checkpoints: the best alone predicts in physical units, and one from before the sensor models loads as such."""

import numpy as np
import pytest
import torch

from stewart.config.compose import compose
from stewart.config.schemas import RunSpec
from stewart.data.dataset import build_dataset
from stewart.model.checkpoints import load_model
from stewart.model.module import ForwardKinematicsModel
from stewart.tracking.spec import LoggerSpec
from stewart.training.train import build, train
from tests.conftest import SMOKE_OVERRIDES, logged_runs, smoke


def test_the_best_checkpoint_alone_predicts_in_physical_units(store):
    cfg = smoke(store)
    metrics = train(cfg).metrics
    run_id = logged_runs(cfg).iloc[-1].run_id
    model = load_model(run_id, LoggerSpec.from_config(cfg.logger))
    assert model.platform.base_radius == 1.5
    settings = RunSpec.from_config(cfg)
    from stewart.training.evaluate import evaluate_split

    dataset = build_dataset(settings.platform, settings.trajectory, settings.data, settings.seed)
    again = evaluate_split(model, dataset, "test", settings.eval, settings.sensor).metrics
    assert again["test/rmse/x"] == pytest.approx(metrics["test/rmse/x"], rel=1e-6)


@pytest.mark.parametrize("name", ["mlp", "lstm"])
def test_a_checkpoint_from_before_the_sensor_models_loads_as_an_exact_18_channel_zero_state_model(tmp_path, name):
    spec = RunSpec.from_config(compose([*SMOKE_OVERRIDES, f"model={name}"]))
    _, trained = build(spec)
    path = tmp_path / "old.ckpt"
    old = {key: value for key, value in trained.hparams.items() if key not in ("inputs", "sensor")}
    old["model"] = {key: value for key, value in old["model"].items() if key != "initial_state"}
    torch.save({"state_dict": trained.state_dict(), "hyper_parameters": old, "pytorch-lightning_version": "2.5"}, path)
    model = load_model(str(path), LoggerSpec.from_config(compose().logger))
    assert isinstance(model, ForwardKinematicsModel)
    assert model.inputs == "lengths_rates_accels"
    assert model.sensor.name == "ideal"
    assert model.spec.initial_state == "zero"
    x = np.full((1, 5, 18), 2.2)
    np.testing.assert_allclose(model.predict_physical(x), trained.predict_physical(x))
