"""Datasets: channels, IK consistency, splits, normalisation, streaming, loaders, cache, export."""

import logging
import subprocess
import sys
from dataclasses import replace

import numpy as np
import pytest
import torch

from stewart import data as data_module
from stewart.channels import INPUT_NAMES, TARGET_NAMES
from stewart.data import (
    DataSpec,
    Normaliser,
    TrajectoryDataModule,
    build_dataset,
    cache_key,
    cache_path,
    export,
    samples,
    split_indices,
)
from stewart.datastore import Chunked, CorruptFileError, read_npz, write_npz
from stewart.kinematics import inverse_kinematics, leg_rates
from stewart.sensors import SensorSpec
from stewart.settings import compose
from stewart.trajectories import TrajectorySpec, draw, motion, time_grid

SMOKE = DataSpec.from_config(compose(["data=smoke", "data.cache_dir=null"]).data)  # 12 × 50 steps, batches of 4
SINE = TrajectorySpec.from_config(compose().trajectory)  # the paper's process
IDEAL = SensorSpec.from_config(compose().sensor)  # the paper's exact inputs


@pytest.fixture
def spec(tmp_path):
    return replace(SMOKE, cache_dir=str(tmp_path / "cache"))


def build(platform, spec, seed=0):
    return build_dataset(platform, SINE, spec, seed)


@pytest.mark.parametrize(
    ("preset", "n", "storage"), [("paper", 100, "memory"), ("paper_100k", 100_000, "stream"), ("smoke", 12, "memory")]
)
def test_presets_compose_and_validate(preset, n, storage):
    spec = DataSpec.from_config(compose([f"data={preset}"]).data)
    assert (spec.n_trajectories, spec.storage) == (n, storage)
    assert spec.split == (0.7, 0.15, 0.15)


def test_inputs_are_the_ik_and_leg_rates_of_the_targets(platform):
    params = draw(platform, SINE, 200, 0.02, seed=0, indices=np.arange(6)).parameters
    inputs, targets = samples(platform, SINE, params, 200, 0.02)
    assert inputs.shape == targets.shape == (6, 200, 18)
    np.testing.assert_allclose(inputs[..., :6], inverse_kinematics(platform, targets[..., :6]), rtol=1e-14)
    rates = leg_rates(platform, targets[..., :6], targets[..., 6:12], targets[..., 12:])
    np.testing.assert_allclose(inputs, np.concatenate(rates, axis=-1), rtol=1e-12, atol=1e-15)
    pose, rate, accel = motion(platform, SINE, params, time_grid(200, 0.02))
    np.testing.assert_allclose(targets, np.concatenate([pose, rate, accel], axis=-1), rtol=1e-14, atol=1e-16)


def test_leg_rates_match_central_differences_of_leg_lengths(platform):
    params = draw(platform, SINE, 1000, 0.02, seed=1, indices=np.arange(4)).parameters
    inputs, _ = samples(platform, SINE, params, 1000, 0.02)
    length, rate, accel = inputs[..., :6], inputs[..., 6:12], inputs[..., 12:]
    dt = 0.02
    # central-difference error is Δt²/6 |L'''| (Δt²/12 |L''''| for the second derivative);
    # bound the higher derivatives by differencing the analytic ones
    jerk = np.abs(np.gradient(accel, dt, axis=1)).max()
    snap = np.abs(np.gradient(np.gradient(accel, dt, axis=1), dt, axis=1)).max()
    rate_err = np.abs((length[:, 2:] - length[:, :-2]) / (2 * dt) - rate[:, 1:-1]).max()
    accel_err = np.abs((length[:, 2:] - 2 * length[:, 1:-1] + length[:, :-2]) / dt**2 - accel[:, 1:-1]).max()
    assert rate_err <= 1.5 * jerk * dt**2 / 6 + 1e-12
    assert accel_err <= 1.5 * snap * dt**2 / 12 + 1e-9


def test_splits_are_disjoint_complete_and_sized():
    splits = split_indices(100, (0.7, 0.15, 0.15), seed=0)
    assert [len(splits[s]) for s in ("train", "val", "test")] == [70, 15, 15]
    np.testing.assert_array_equal(np.sort(np.concatenate(list(splits.values()))), np.arange(100))
    assert not np.array_equal(splits["train"], split_indices(100, (0.7, 0.15, 0.15), seed=1)["train"])


def test_normaliser_maps_training_range_to_minus_one_one_and_back(platform, spec):
    dataset = build(platform, spec)
    inputs, targets = dataset.fetch(dataset.splits["train"])
    for normaliser, values in ((dataset.input_normaliser, inputs), (dataset.target_normaliser, targets)):
        y = normaliser.transform(values)
        np.testing.assert_allclose(y.min(axis=(0, 1)), -1.0, atol=1e-12)
        np.testing.assert_allclose(y.max(axis=(0, 1)), 1.0, atol=1e-12)
        np.testing.assert_allclose(normaliser.inverse(y), values, rtol=1e-14, atol=1e-15)
        restored = Normaliser.from_dict(normaliser.to_dict())
        np.testing.assert_array_equal(restored.minimum, normaliser.minimum)
        np.testing.assert_array_equal(restored.maximum, normaliser.maximum)


def test_a_constant_channel_maps_to_zero_and_back():
    normaliser = Normaliser(np.array([0.0, 2.0]), np.array([1.0, 2.0]))
    x = np.array([[0.5, 2.0], [1.0, 2.0]])
    y = normaliser.transform(x)
    np.testing.assert_array_equal(y, [[0.0, 0.0], [1.0, 0.0]])
    np.testing.assert_array_equal(normaliser.inverse(y), x)


def test_same_seed_same_data_other_seed_other_data(platform):
    a, b, c = (build(platform, SMOKE, seed) for seed in (0, 0, 1))
    np.testing.assert_array_equal(a.inputs, b.inputs)
    np.testing.assert_array_equal(a.targets, b.targets)
    assert not np.array_equal(a.inputs, c.inputs)


def test_streamed_and_materialised_datasets_serve_identical_trajectories(platform):
    memory = build(platform, SMOKE)
    stream = build(platform, replace(SMOKE, storage="stream", chunk_trajectories=5))
    assert stream.inputs is None
    for split in ("train", "val", "test"):
        idx = memory.splits[split]
        np.testing.assert_array_equal(stream.splits[split], idx)
        for got, want in zip(stream.fetch(idx), memory.fetch(idx), strict=True):
            np.testing.assert_array_equal(got, want)
        np.testing.assert_array_equal(stream.ranges[split], memory.ranges[split])


def test_trajectory_i_does_not_depend_on_the_dataset_size(platform):
    small = build(platform, SMOKE)
    large = build(platform, replace(SMOKE, n_trajectories=40))
    for got, want in zip(small.fetch(np.arange(12)), large.fetch(np.arange(12)), strict=True):
        np.testing.assert_array_equal(got, want)


def test_loaders_yield_float32_normalised_whole_trajectories(platform, spec):
    module = TrajectoryDataModule(platform, SINE, spec, IDEAL, seed=0)
    dataset = module.dataset
    batches = list(module.train_dataloader())
    assert [b[0].shape for b in batches] == [(4, 50, 18), (4, 50, 18)]
    assert all(x.dtype == torch.float32 and y.dtype == torch.float32 for x, y in batches)
    # every row is one training trajectory, normalised, with its time order intact
    inputs, _ = dataset.fetch(dataset.splits["train"])
    expected = dataset.input_normaliser.transform(inputs).astype(np.float32)
    rows = torch.cat([x for x, _ in batches]).numpy()
    matches = [np.flatnonzero((expected == row).all(axis=(1, 2))) for row in rows]
    assert sorted(int(m[0]) for m in matches) == list(range(8))
    assert [len(b[0]) for b in module.val_dataloader()] == [2]


def test_windowed_training_visits_every_step_once_an_epoch_and_evaluates_whole_trajectories(platform, spec):
    windowed = replace(spec, window=10, batch_size=7)
    module = TrajectoryDataModule(platform, SINE, windowed, IDEAL, seed=0)
    dataset = module.dataset
    batches = list(module.train_dataloader())
    assert {b[0].shape[1:] for b in batches} == {(10, 18)}
    assert sum(len(b[0]) for b in batches) == 8 * 50 // 10
    inputs, targets = dataset.fetch(dataset.splits["train"])
    x = dataset.input_normaliser.transform(inputs).astype(np.float32).reshape(8 * 5, 10, 18)
    y = dataset.target_normaliser.transform(targets).astype(np.float32).reshape(8 * 5, 10, 18)
    seen = torch.cat([b[0] for b in batches]).numpy()
    order = [int(np.flatnonzero((x == window).all(axis=(1, 2)))[0]) for window in seen]
    assert sorted(order) == list(range(40))  # each window once, its steps in time order
    assert np.array_equal(torch.cat([b[1] for b in batches]).numpy(), y[order])  # with its own targets
    # validation: whole trajectories, about as many steps a batch as training (7 × 10 steps -> 1 trajectory)
    assert [b[0].shape for b in module.val_dataloader()] == [(1, 50, 18), (1, 50, 18)]


def test_burn_in_windows_overlap_so_that_their_scored_steps_tile_each_trajectory(platform, spec):
    module = TrajectoryDataModule(platform, SINE, replace(spec, window=10, burn_in=4, batch_size=100), IDEAL, seed=0)
    dataset = module.dataset
    ((x, y),) = list(module.train_dataloader())
    per_trajectory = (50 - 4) // (10 - 4)  # windows start every 6 steps
    assert x.shape == (8 * per_trajectory, 10, 18)
    assert y.shape == (8 * per_trajectory, 6, 18)  # targets of the last 6 steps of each window
    inputs, targets = dataset.fetch(dataset.splits["train"])
    xn = dataset.input_normaliser.transform(inputs).astype(np.float32)
    yn = dataset.target_normaliser.transform(targets).astype(np.float32)
    scored = {trajectory: [] for trajectory in range(8)}
    for window, window_targets in zip(x.numpy(), y.numpy(), strict=True):
        trajectory, start = np.argwhere((xn == window[0]).all(axis=-1))[0]
        np.testing.assert_array_equal(window, xn[trajectory, start : start + 10])
        np.testing.assert_array_equal(window_targets, yn[trajectory, start + 4 : start + 10])
        scored[int(trajectory)] += range(start + 4, start + 10)
    assert all(sorted(steps) == list(range(4, 4 + 6 * per_trajectory)) for steps in scored.values())


@pytest.mark.parametrize(("window", "burn_in"), [(None, 4), (10, 10), (10, -1)])
def test_a_burn_in_needs_a_longer_window(spec, window, burn_in):
    with pytest.raises(ValueError, match=r"data\.burn_in"):
        replace(spec, window=window, burn_in=burn_in)


def test_single_step_windows_mix_steps_of_all_trajectories_in_a_batch(platform, spec):
    module = TrajectoryDataModule(platform, SINE, replace(spec, window=1, batch_size=400), IDEAL, seed=0)
    dataset = module.dataset
    ((x, _),) = list(module.train_dataloader())
    assert x.shape == (400, 1, 18)
    inputs, _ = dataset.fetch(dataset.splits["train"])
    expected = dataset.input_normaliser.transform(inputs).astype(np.float32)
    trajectory_of = [int(np.argwhere((expected == row).all(axis=-1))[0, 0]) for row in x[:20, 0].numpy()]
    assert len(set(trajectory_of)) > 3


def test_training_order_is_shuffled_each_epoch_and_seeded(platform, spec):
    def epoch_orders(seed):
        module = TrajectoryDataModule(platform, SINE, replace(spec, batch_size=8), IDEAL, seed=seed)
        loader = module.train_dataloader()
        return [next(iter(loader))[0][:, 0, 0].tolist() for _ in range(3)]

    first = epoch_orders(0)
    assert first == epoch_orders(0)
    assert first[0] != first[1] or first[1] != first[2]
    assert first != epoch_orders(1)


def test_second_build_comes_from_the_cache(platform, spec, monkeypatch):
    first = build(platform, spec)
    assert list((spec_dir := cache_path(spec.cache_dir, cache_key(platform, SINE, spec, 0))).parent.iterdir()) == [
        spec_dir
    ]
    monkeypatch.setattr(data_module, "_generate", lambda *a, **k: pytest.fail("regenerated despite a cache"))
    second = build(platform, spec)
    np.testing.assert_array_equal(first.inputs, second.inputs)
    assert first.acceptance_rate == second.acceptance_rate


@pytest.mark.parametrize("damage", ["truncate", "flip", "garbage"])
def test_a_corrupt_cache_is_reported_and_regenerated(platform, spec, caplog, damage):
    first = build(platform, spec)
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
        again = build(platform, spec)
    assert "unusable" in caplog.text
    np.testing.assert_array_equal(again.inputs, first.inputs)
    read_npz(path)  # rewritten intact


def test_a_cache_file_for_another_configuration_is_not_used(platform, spec, caplog):
    other = replace(spec, n_trajectories=15)
    build(platform, other)
    source = cache_path(spec.cache_dir, cache_key(platform, SINE, other, 0))
    target = cache_path(spec.cache_dir, cache_key(platform, SINE, spec, 0))
    source.rename(target)
    with caplog.at_level(logging.WARNING, logger="stewart.data"):
        dataset = build(platform, spec)
    assert "does not match" in caplog.text
    assert len(dataset.parameters) == 12


def test_an_interrupted_write_leaves_nothing_behind(tmp_path):
    def chunks():
        yield np.zeros((2, 3))
        raise KeyboardInterrupt

    with pytest.raises(KeyboardInterrupt):
        write_npz(tmp_path / "x.npz", {"a": Chunked((4, 3), np.dtype(float), chunks())})
    assert list(tmp_path.iterdir()) == []


def test_read_npz_rejects_a_damaged_file(tmp_path):
    (tmp_path / "bad.npz").write_bytes(b"PK\x03\x04 broken")
    with pytest.raises(CorruptFileError, match=r"bad\.npz"):
        read_npz(tmp_path / "bad.npz")


@pytest.mark.parametrize("storage", ["memory", "stream"])
def test_export_writes_the_three_splits(platform, tmp_path, storage):
    dataset = build(platform, replace(SMOKE, storage=storage, chunk_trajectories=3))
    paths = export(dataset, tmp_path / "out")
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


@pytest.mark.parametrize(
    ("key", "value"),
    [
        ("n_steps", 1),
        ("dt", 0.0),
        ("dt", -0.02),
        ("n_trajectories", 2),
        ("split", (0.7, 0.2, 0.2)),
        ("split", (1.0, 0.0, 0.0)),
        ("split", (0.7, -0.15, 0.45)),
        ("storage", "disk"),
        ("batch_size", 0),
        ("chunk_trajectories", 0),
        ("num_workers", -1),
        ("window", 0),
        ("window", 51),
    ],
)
def test_bad_data_config_values_name_the_key(key, value):
    with pytest.raises(ValueError, match=f"data.{key}"):
        replace(SMOKE, **{key: value})


def test_windows_need_materialised_samples():
    with pytest.raises(ValueError, match=r"data\.window needs data\.storage=memory"):
        replace(SMOKE, window=5, storage="stream")


def test_unknown_data_key_is_rejected():
    with pytest.raises(ValueError, match="n_traj"):
        DataSpec.from_config({"n_traj": 10})


@pytest.mark.parametrize(
    ("overrides", "counts"),
    [
        (["data.n_trajectories=20", "seed=3"], "trajectories: 20 × 50 steps (train 14, val 3, test 3)"),
        (["trajectory=mixture", "data.n_steps=200"], "trajectories: 12 × 200 steps"),  # any family
    ],
)
def test_stewart_data_cli_generates_reports_and_exports(tmp_path, overrides, counts):
    out = tmp_path / "export"
    result = subprocess.run(
        [
            sys.executable,
            "-m",
            "stewart.generate",
            "data=smoke",
            *overrides,
            f"data.cache_dir={tmp_path / 'cache'}",
            f"data.export_dir={out}",
            f"hydra.run.dir={tmp_path / 'hydra'}",
        ],
        capture_output=True,
        text=True,
        check=True,
        timeout=300,
    )
    assert counts in result.stdout
    assert "stroke-limit acceptance:" in result.stdout
    assert "steps/s" in result.stdout
    assert "roll_rate" in result.stdout
    assert sorted(p.name for p in out.iterdir()) == ["test.npz", "train.npz", "val.npz"]


@pytest.mark.parametrize("name", ["multisine", "chirp", "point_to_point", "smooth_random", "mixture"])
def test_every_family_makes_a_dataset_that_caches_streams_and_exports_alike(platform, tmp_path, name):
    process = TrajectorySpec.from_config(compose([f"trajectory={name}"]).trajectory)
    spec = replace(SMOKE, n_steps=200, cache_dir=str(tmp_path / "cache"))  # 4 s: room for a 2 s dwell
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
    written = export(made, tmp_path / "export")
    with np.load(written[2]) as exported:
        assert exported["inputs"].shape == (len(test), 200, 18)
