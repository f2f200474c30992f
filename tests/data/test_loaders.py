"""Loaders: normalised float32 batches, windows that tile each trajectory, noise fresh each epoch, seeded shuffles."""

from dataclasses import replace

import numpy as np
import torch

from stewart.config.compose import compose
from stewart.core.sensors import SensorSpec
from stewart.data.loaders import TrajectoryDataModule
from tests.conftest import SMOKE_OVERRIDES, module
from tests.data.conftest import SINE

IDEAL = SensorSpec.from_config(compose().sensor)  # the paper's exact inputs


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
    exact = module("data.window=1", "data.batch_size=1000", base=tuple(SMOKE_OVERRIDES)).train_dataloader()
    assert torch.equal(epoch_inputs(exact, 0), epoch_inputs(exact, 1))  # no sensor noise: the same inputs


def test_a_lengths_only_model_is_served_the_six_lengths_and_normalised_on_them():
    data = module("data.inputs=lengths")
    x, y = next(iter(data.train_dataloader()))
    assert x.shape[-1] == 6
    assert y.shape[-1] == 18
    assert data.dataset.input_normaliser.minimum.shape == (6,)
