"""Fixtures and helpers shared by the tests of this folder."""

from dataclasses import asdict, replace

import pytest

from stewart.config.compose import compose
from stewart.config.schemas import RunSpec
from stewart.core import channels
from stewart.data.dataset import build_dataset
from stewart.model.module import ForwardKinematicsModel
from stewart.model.specs import ModelSpec, learner_of
from stewart.training.train import build
from tests.conftest import ENCODER_OVERRIDES


@pytest.fixture(scope="module")
def smoke_dataset(tmp_path_factory):
    cfg = compose(["experiment=smoke", f"data.cache_dir={tmp_path_factory.mktemp('cache')}"])
    settings = RunSpec.from_config(cfg)
    return settings, build_dataset(settings.platform, settings.trajectory, settings.data, settings.seed)


def changed(model: ModelSpec, **changes) -> ModelSpec:
    """`model` with `changes`, of the kind ``changes["name"]`` names if it names one (dataclasses.replace keeps
    the class)."""
    return learner_of(changes.get("name", model.name))(**(asdict(model) | changes))


def untrained(smoke_dataset, **model):
    settings, dataset = smoke_dataset
    spec = changed(settings.model, **model)
    return ForwardKinematicsModel.create(
        spec,
        settings.loss,
        settings.optim,
        dataset.input_normaliser,
        dataset.target_normaliser,
        settings.platform,
        settings.data.inputs,
        settings.sensor,
    )


@pytest.fixture(scope="module")
def lengths_only():
    """An untrained lengths-only LSTM and an 18-channel MLP on smoke data, and two test trajectories' exact legs
    and poses."""
    spec = RunSpec.from_config(compose([*ENCODER_OVERRIDES, "data.inputs=lengths", "model.num_layers=2"]))
    _, lstm = build(spec)
    _, mlp = build(
        replace(spec, data=replace(spec.data, inputs="lengths_rates_accels"), model=changed(spec.model, name="mlp"))
    )
    data = build_dataset(spec.platform, spec.trajectory, spec.data, spec.seed)
    inputs, truth = data.fetch(data.splits["test"][:2])
    return lstm, mlp, channels.split(inputs), truth
