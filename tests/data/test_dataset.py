"""Datasets: the same seed the same data, streamed as materialised, the cache, sensor noise, exports."""

import logging
from dataclasses import replace

import numpy as np
import pytest
import torch

from stewart.config.compose import compose
from stewart.config.schemas import RunSpec
from stewart.core import channels
from stewart.core.channels import INPUT_NAMES, TARGET_NAMES
from stewart.core.kinematics import leg_rates
from stewart.core.npz import read_npz
from stewart.core.trajectories import TrajectorySpec
from stewart.data import dataset as data_module
from stewart.data.dataset import build_dataset, cache_key, cache_path, write_splits
from tests.conftest import ENCODER_OVERRIDES, SMOKE_OVERRIDES, module
from tests.data.conftest import SINE, SMOKE_DATA, build_sine


def test_same_seed_same_data_other_seed_other_data(platform):
    a, b, c = (build_sine(platform, SMOKE_DATA, seed) for seed in (0, 0, 1))
    np.testing.assert_array_equal(a.inputs, b.inputs)
    np.testing.assert_array_equal(a.targets, b.targets)
    assert not np.array_equal(a.inputs, c.inputs)


def test_streamed_and_materialised_datasets_serve_identical_trajectories(platform):
    memory = build_sine(platform, SMOKE_DATA)
    stream = build_sine(platform, replace(SMOKE_DATA, storage="stream", chunk_trajectories=5))
    assert stream.inputs is None
    for split in ("train", "val", "test"):
        idx = memory.splits[split]
        np.testing.assert_array_equal(stream.splits[split], idx)
        for got, want in zip(stream.fetch(idx), memory.fetch(idx), strict=True):
            np.testing.assert_array_equal(got, want)
        np.testing.assert_array_equal(stream.ranges[split], memory.ranges[split])


def test_trajectory_i_does_not_depend_on_the_dataset_size(platform):
    small = build_sine(platform, SMOKE_DATA)
    large = build_sine(platform, replace(SMOKE_DATA, n_trajectories=40))
    for got, want in zip(small.fetch(np.arange(12)), large.fetch(np.arange(12)), strict=True):
        np.testing.assert_array_equal(got, want)


def test_second_build_comes_from_the_cache(platform, spec, monkeypatch):
    first = build_sine(platform, spec)
    assert list((spec_dir := cache_path(spec.cache_dir, cache_key(platform, SINE, spec, 0))).parent.iterdir()) == [
        spec_dir
    ]
    monkeypatch.setattr(data_module, "_generate", lambda *a, **k: pytest.fail("regenerated despite a cache"))
    second = build_sine(platform, spec)
    np.testing.assert_array_equal(first.inputs, second.inputs)
    assert first.acceptance_rate == second.acceptance_rate


@pytest.mark.parametrize("damage", ["truncate", "flip", "garbage"])
def test_a_corrupt_cache_is_reported_and_regenerated(platform, spec, caplog, damage):
    first = build_sine(platform, spec)
    path = cache_path(spec.cache_dir, cache_key(platform, SINE, spec, 0))
    raw = bytearray(path.read_bytes())
    if damage == "truncate":
        raw = raw[: len(raw) // 2]
    elif damage == "flip":
        raw[len(raw) // 2] ^= 0xFF  # inside the sample arrays
    else:
        raw = bytearray(b"not a zip file")
    path.write_bytes(bytes(raw))
    with caplog.at_level(logging.WARNING, logger="stewart.data"):
        again = build_sine(platform, spec)
    assert "unusable" in caplog.text
    np.testing.assert_array_equal(again.inputs, first.inputs)
    read_npz(path)  # rewritten intact


def test_a_cache_file_for_another_configuration_is_not_used(platform, spec, caplog):
    other = replace(spec, n_trajectories=15)
    build_sine(platform, other)
    source = cache_path(spec.cache_dir, cache_key(platform, SINE, other, 0))
    target = cache_path(spec.cache_dir, cache_key(platform, SINE, spec, 0))
    source.rename(target)
    with caplog.at_level(logging.WARNING, logger="stewart.data"):
        dataset = build_sine(platform, spec)
    assert "does not match" in caplog.text
    assert len(dataset.parameters) == 12


@pytest.mark.parametrize("storage", ["memory", "stream"])
def test_export_writes_the_three_splits(platform, tmp_path, storage):
    dataset = build_sine(platform, replace(SMOKE_DATA, storage=storage, chunk_trajectories=3))
    paths = write_splits(dataset, tmp_path / "out")
    assert [p.name for p in paths] == ["train.npz", "val.npz", "test.npz"]
    with np.load(paths[0]) as train:
        assert train["inputs"].shape == train["targets"].shape == (8, 50, 18)
        assert train["inputs"].dtype == np.float64
        assert tuple(train["input_names"]) == INPUT_NAMES
        assert tuple(train["target_names"]) == TARGET_NAMES
        np.testing.assert_array_equal(train["trajectory_index"], dataset.splits["train"])
        np.testing.assert_array_equal(train["t"], np.arange(50) * 0.02)
        inputs, targets = dataset.fetch(dataset.splits["train"])
        np.testing.assert_array_equal(train["inputs"], inputs)
        np.testing.assert_array_equal(train["targets"], targets)


@pytest.mark.parametrize("name", ["multisine", "chirp", "point_to_point", "smooth_random", "mixture"])
def test_every_family_makes_a_dataset_that_caches_streams_and_exports_alike(platform, tmp_path, name):
    process = TrajectorySpec.from_config(compose([f"trajectory={name}"]).trajectory)
    spec = replace(SMOKE_DATA, n_steps=200, cache_dir=str(tmp_path / "cache"))  # 4 s: room for a 2 s dwell
    made = build_dataset(platform, process, spec, 0)
    cached = build_dataset(platform, process, spec, 0)
    streamed = build_dataset(platform, process, replace(spec, storage="stream", cache_dir=None), 0)
    test = made.splits["test"]
    inputs, targets = made.fetch(test)
    for other in (cached, streamed):
        np.testing.assert_array_equal(other.fetch(test)[0], inputs)
        np.testing.assert_array_equal(other.fetch(test)[1], targets)
    lengths, rates, accels = leg_rates(platform, targets[..., :6], targets[..., 6:12], targets[..., 12:])
    np.testing.assert_allclose(inputs, np.concatenate([lengths, rates, accels], axis=-1), atol=1e-12)
    written = write_splits(made, tmp_path / "export")
    with np.load(written[2]) as exported:
        assert exported["inputs"].shape == (len(test), 200, 18)


def test_validation_and_test_noise_is_fixed_across_calls_and_runs():
    def inputs(split: str) -> torch.Tensor:
        data = module()
        loader = data.val_dataloader() if split == "val" else data.test_dataloader()
        loader.sampler.set_epoch(3)  # Lightning sets it on validation loaders too: it must change nothing
        return torch.cat([x for x, _ in loader])

    for split in ("val", "test"):
        assert torch.equal(inputs(split), inputs(split))
    exact = module(base=tuple(SMOKE_OVERRIDES))
    data = exact.dataset
    truth = data.input_normaliser.transform(data.fetch(data.splits["val"])[0]).astype(np.float32)
    assert not np.array_equal(inputs("val").numpy(), truth)  # it is measured, not exact


def test_a_trajectory_reads_the_same_noise_in_any_batch():
    data = module().dataset
    sensor = RunSpec.from_config(compose(ENCODER_OVERRIDES)).sensor
    indices = data.splits["test"]
    whole, _ = data.read(indices, sensor)
    parts = np.concatenate([data.read(indices[k : k + 1], sensor)[0] for k in range(len(indices))])
    np.testing.assert_array_equal(whole, parts)
    counts = whole[..., channels.POSE] / (sensor.resolution_um * 1e-6)
    np.testing.assert_allclose(counts, np.round(counts), atol=1e-6)  # lengths in whole counts
