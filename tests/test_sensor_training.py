"""Training through a sensor model: noise fresh each training epoch and fixed on validation and test, the
channels a model reads (``data.inputs``), and lengths-only models behind ``stewart.fk``."""

from dataclasses import replace

import mlflow
import numpy as np
import pytest
import torch

from stewart import channels
from stewart.data import TrajectoryDataModule, build_dataset
from stewart.fk import HybridFK, LearnedFK
from stewart.model import ForwardKinematicsModel, load_model
from stewart.settings import RunSpec, compose
from stewart.tracking import LoggerSpec
from stewart.train import build, train

SMOKE = ["experiment=smoke", "data.cache_dir=null"]
ENCODER = [*SMOKE, "sensor=encoder", "sensor.window=9"]


def module(*overrides: str, base: tuple[str, ...] = tuple(ENCODER)) -> TrajectoryDataModule:
    spec = RunSpec.from_config(compose([*base, *overrides]))
    return TrajectoryDataModule(spec.platform, spec.trajectory, spec.data, spec.sensor, spec.seed)


def epoch_inputs(loader, epoch: int) -> torch.Tensor:
    """One training epoch's inputs as Lightning drives it (``set_epoch`` first), each window in the order of
    its exact targets, so epochs of different shuffles compare item by item."""
    loader.sampler.set_epoch(epoch)
    x, y = (torch.cat(parts) for parts in zip(*loader, strict=True))
    return x[np.lexsort(y.reshape(len(y), -1).numpy().T)]


def test_training_noise_is_drawn_afresh_each_epoch_but_the_same_for_an_epoch():
    loader = module().train_dataloader()
    first, again, second = (epoch_inputs(loader, e) for e in (0, 0, 1))
    assert torch.equal(first, again)  # an epoch's noise is a function of the seed and the epoch alone
    assert not torch.equal(first, second)


def test_single_step_windows_read_new_noise_each_epoch():
    loader = module("data.window=1", "data.batch_size=1000").train_dataloader()
    first, again, second = (epoch_inputs(loader, e) for e in (0, 0, 1))
    assert first.shape == (400, 1, 18)
    assert torch.equal(first, again)
    assert not torch.equal(first, second)
    exact = module("data.window=1", "data.batch_size=1000", base=tuple(SMOKE)).train_dataloader()
    assert torch.equal(epoch_inputs(exact, 0), epoch_inputs(exact, 1))  # no sensor noise: the same inputs


def test_validation_and_test_noise_is_fixed_across_calls_and_runs():
    def inputs(split: str) -> torch.Tensor:
        data = module()
        loader = data.val_dataloader() if split == "val" else data.test_dataloader()
        loader.sampler.set_epoch(3)  # Lightning sets it on validation loaders too: it must change nothing
        return torch.cat([x for x, _ in loader])

    for split in ("val", "test"):
        assert torch.equal(inputs(split), inputs(split))
    exact = module(base=tuple(SMOKE))
    data = exact.dataset
    truth = data.input_normaliser.transform(data.fetch(data.splits["val"])[0]).astype(np.float32)
    assert not np.array_equal(inputs("val").numpy(), truth)  # it is measured, not exact


def test_a_trajectory_reads_the_same_noise_in_any_batch():
    data = module().dataset
    sensor = RunSpec.from_config(compose(ENCODER)).sensor
    indices = data.splits["test"]
    whole, _ = data.read(indices, sensor)
    parts = np.concatenate([data.read(indices[k : k + 1], sensor)[0] for k in range(len(indices))])
    np.testing.assert_array_equal(whole, parts)
    counts = whole[..., channels.POSE] / (sensor.resolution_um * 1e-6)
    np.testing.assert_allclose(counts, np.round(counts), atol=1e-6)  # lengths in whole counts


def test_a_lengths_only_model_is_served_the_six_lengths_and_normalised_on_them():
    data = module("data.inputs=lengths")
    x, y = next(iter(data.train_dataloader()))
    assert x.shape[-1] == 6
    assert y.shape[-1] == 18
    assert data.dataset.input_normaliser.minimum.shape == (6,)


@pytest.mark.parametrize(
    ("overrides", "key"),
    [
        (["data.inputs=rates"], "data.inputs"),
        (["sensor.window=60"], r"sensor\.window \(60\) is longer than the data \(50 steps\)"),
        (["sensor.resolution_um=-1"], "sensor.resolution_um"),
    ],
)
def test_a_bad_sensor_or_inputs_value_names_the_key(overrides, key):
    with pytest.raises(ValueError, match=key):
        RunSpec.from_config(compose([*ENCODER, *overrides]))


@pytest.fixture(scope="module")
def lengths_only():
    """An untrained lengths-only LSTM and an 18-channel MLP on smoke data, and two test trajectories' exact legs
    and poses."""
    spec = RunSpec.from_config(compose([*ENCODER, "data.inputs=lengths", "model.num_layers=2"]))
    _, lstm = build(spec)
    _, mlp = build(
        replace(spec, data=replace(spec.data, inputs="lengths_rates_accels"), model=replace(spec.model, name="mlp"))
    )
    data = build_dataset(spec.platform, spec.trajectory, spec.data, spec.seed)
    inputs, truth = data.fetch(data.splits["test"][:2])
    return lstm, mlp, channels.split(inputs), truth


def test_a_lengths_only_model_predicts_in_batch_and_streaming_alike(lengths_only):
    lstm, _, (lengths, _, _), _ = lengths_only
    learned = LearnedFK(lstm)
    assert not learned.takes_rates
    whole = np.concatenate(learned.predict(lengths), axis=-1)[0]
    for fast in (True, False):
        stepper = learned.stream(fast=fast)
        steps = np.stack([np.concatenate(stepper.step(L)) for L in lengths[0]])
        np.testing.assert_allclose(steps, whole, rtol=1e-4, atol=1e-6)
    hybrid = HybridFK(learned).predict(lengths)
    np.testing.assert_array_equal(hybrid[1], learned.predict(lengths)[1])  # no leg rates: its own rates stand
    first = HybridFK(learned).stream().step(lengths[0, 0])
    np.testing.assert_allclose(np.concatenate(first), np.concatenate([x[0, 0] for x in hybrid]), rtol=1e-4, atol=1e-6)


def test_rates_go_only_to_a_model_that_reads_them(lengths_only):
    lstm, mlp, (lengths, rates, accels), _ = lengths_only
    with pytest.raises(ValueError, match="reads the leg lengths alone"):
        LearnedFK(lstm).predict(lengths, rates, accels)
    with pytest.raises(ValueError, match="reads the leg lengths alone"):
        LearnedFK(lstm).stream().step(lengths[0, 0], rates[0, 0], accels[0, 0])
    with pytest.raises(ValueError, match="pass all three"):
        LearnedFK(mlp).predict(lengths)
    assert LearnedFK(mlp).predict(lengths, rates, accels)[0].shape == lengths.shape


def test_a_lengths_only_encoder_run_carries_its_sensor_and_inputs(tmp_path):
    store = [f"logger.tracking_uri=sqlite:///{tmp_path / 'mlflow.db'}", f"logger.artifact_location={tmp_path / 'a'}"]
    cfg = compose([*ENCODER, *store, "data.inputs=lengths"])
    first, second = train(cfg), train(cfg)
    assert first["test/rmse/x"] == second["test/rmse/x"]  # fixed test noise: reproducible metrics
    mlflow.set_tracking_uri(LoggerSpec.from_config(cfg.logger).uri)
    run_id = mlflow.search_runs(experiment_names=["stewart"]).iloc[0].run_id
    learned = LearnedFK.load(run_id, LoggerSpec.from_config(cfg.logger))
    assert learned.model.inputs == "lengths"
    assert learned.sensor.name == "encoder"
    assert learned.sensor.window == 9
    lengths = np.full((1, 50, 6), 2.2)
    assert learned.predict(lengths)[0].shape == (1, 50, 6)


@pytest.mark.parametrize("name", ["mlp", "lstm"])
def test_a_checkpoint_from_before_the_sensor_models_loads_as_an_exact_18_channel_zero_state_model(tmp_path, name):
    spec = RunSpec.from_config(compose([*SMOKE, f"model={name}"]))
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


def test_a_hybrid_with_learned_rates_refines_the_pose_and_keeps_the_networks_rates(lengths_only):
    _, mlp, legs, truth = lengths_only
    learned = LearnedFK(mlp)
    network = learned.predict(*legs)
    exact = HybridFK(learned, max_iter=50).predict(*legs)
    kept = HybridFK(learned, max_iter=50, learned_rates=True).predict(*legs)
    np.testing.assert_allclose(exact[0], truth[..., channels.POSE], atol=1e-9)  # NR's pose of the lengths
    np.testing.assert_array_equal(kept[0], exact[0])
    np.testing.assert_array_equal(kept[1], network[1])
    np.testing.assert_array_equal(kept[2], network[2])
    assert not np.allclose(exact[1], network[1])  # the exact pose rates are another answer
    step = HybridFK(learned, max_iter=50, learned_rates=True).stream().step(*(x[0, 0] for x in legs))
    np.testing.assert_allclose(np.concatenate(step), np.concatenate([x[0, 0] for x in kept]), rtol=1e-4, atol=1e-6)
