"""Serving a dataset to Lightning: normalised float32 batches of whole trajectories or windows, read through the
run's sensor model, noise fresh every training epoch and fixed on validation and test."""

from __future__ import annotations

from collections.abc import Iterator
from functools import cached_property

import lightning as L
import numpy as np
import torch
from torch.utils.data import BatchSampler, DataLoader, RandomSampler, SequentialSampler

from stewart.core.channels import INPUT_SETS
from stewart.core.kinematics import PlatformSpec
from stewart.core.sensors import SensorSpec
from stewart.core.trajectories import TrajectorySpec
from stewart.data.dataset import Dataset, build_dataset
from stewart.data.spec import DataSpec

Batch = tuple[int | None, list[int]]  # (training epoch, or None for fixed noise; positions within the split)


class EpochBatches(BatchSampler):
    """Batches of positions, each tagged with the epoch whose sensor noise it reads: the training epoch
    Lightning passes to ``set_epoch`` with `augment` (noise fresh every epoch), None without (fixed)."""

    def __init__(self, sampler: torch.utils.data.Sampler[int], batch_size: int, augment: bool) -> None:
        super().__init__(sampler, batch_size, drop_last=False)
        self.augment = augment
        self.epoch = 0

    def set_epoch(self, epoch: int) -> None:
        self.epoch = epoch

    def __iter__(self) -> Iterator[Batch]:  # type: ignore[override]
        epoch = self.epoch if self.augment else None
        for batch in super().__iter__():
            yield epoch, batch


class SplitBatches(torch.utils.data.Dataset):
    """One split served as normalised float32 batches: item (epoch, [positions]) -> (inputs, targets),
    (B, T, C) and (B, T, 18), the inputs as `sensor` reads them and only the channels a model reads.

    Indexed by a list of positions within the split (an :class:`EpochBatches` drives it), so a
    streamed dataset generates a whole batch in one call.
    """

    def __init__(self, dataset: Dataset, split: str, sensor: SensorSpec) -> None:
        self.dataset, self.sensor = dataset, sensor
        self.indices = dataset.splits[split]
        self.served = INPUT_SETS[dataset.spec.inputs]
        self.input_normaliser = dataset.input_normaliser
        self.target_normaliser = dataset.target_normaliser

    def __len__(self) -> int:
        return len(self.indices)

    def __getitem__(self, batch: Batch) -> tuple[torch.Tensor, torch.Tensor]:
        epoch, positions = batch
        inputs, targets = self.dataset.read(self.indices[np.asarray(positions)], self.sensor, epoch)
        return (
            torch.from_numpy(self.input_normaliser.transform(inputs[..., self.served]).astype(np.float32)),
            torch.from_numpy(self.target_normaliser.transform(targets).astype(np.float32)),
        )


class SplitWindows(torch.utils.data.Dataset):
    """The training split cut into windows of `window` steps: item (epoch, [positions]) -> inputs
    (B, window, C) and targets (B, window - burn_in, 18) of the window's last steps, read through `sensor`
    as whole trajectories (a causal rate estimate needs the history before a window), the noise of the
    batch's epoch. A network is scored on the targets' steps only: the first `burn_in` steps warm it up.

    Windows start every window - burn_in steps, so their scored steps tile the trajectory: position w is
    window w mod P of trajectory w // P, P = (T - burn_in) // (window - burn_in), and one epoch of a random
    order scores every step once but the first burn_in and a last partial window.
    The split is normalised to float32 once an epoch (once, for an exact sensor).
    """

    def __init__(self, dataset: Dataset, split: str, window: int, sensor: SensorSpec) -> None:
        self.dataset, self.sensor, self.window = dataset, sensor, window
        self.burn_in = dataset.spec.burn_in
        self.stride = window - self.burn_in
        self.indices = dataset.splits[split]
        self.served = INPUT_SETS[dataset.spec.inputs]
        self.per_trajectory = (dataset.spec.n_steps - self.burn_in) // self.stride
        _, targets = dataset.fetch(self.indices)
        self.targets = torch.from_numpy(dataset.target_normaliser.transform(targets).astype(np.float32))
        self.inputs: torch.Tensor | None = None
        self.read_epoch: int | None = None

    def _read(self, epoch: int | None) -> torch.Tensor:
        inputs, _ = self.dataset.read(self.indices, self.sensor, epoch)
        self.read_epoch = epoch
        normalised = self.dataset.input_normaliser.transform(inputs[..., self.served])
        return torch.from_numpy(normalised.astype(np.float32))

    def __len__(self) -> int:
        return len(self.indices) * self.per_trajectory

    def __getitem__(self, batch: Batch) -> tuple[torch.Tensor, torch.Tensor]:
        epoch, positions = batch
        if self.inputs is None or (epoch != self.read_epoch and not self.sensor.exact):
            self.inputs = self._read(epoch)
        position = torch.as_tensor(positions)
        trajectory, slot = position // self.per_trajectory, position % self.per_trajectory
        steps = (slot * self.stride)[:, None] + torch.arange(self.window)
        rows = trajectory[:, None]
        return self.inputs[rows, steps], self.targets[rows, steps[:, self.burn_in :]]


class TrajectoryDataModule(L.LightningDataModule):
    """Train/val/test loaders of normalised float32 batches, inputs (B, T, C) as `sensor` reads them.

    Training batches shuffle trajectories (or, with ``data.window``, windows)
    every epoch from a generator seeded with `seed`, with sensor noise drawn afresh
    each epoch; time order inside a trajectory or a window is never touched.
    Validation and test batches are always whole trajectories, in order, with
    fixed noise; with windows, each holds about as many steps as a training batch.
    """

    def __init__(
        self, platform: PlatformSpec, process: TrajectorySpec, spec: DataSpec, sensor: SensorSpec, seed: int
    ) -> None:
        super().__init__()
        self.platform, self.process, self.spec, self.sensor, self.seed = platform, process, spec, sensor, seed

    @cached_property
    def dataset(self) -> Dataset:
        """The dataset, built (or loaded from the cache) on first use."""
        return build_dataset(self.platform, self.process, self.spec, self.seed)

    def setup(self, stage: str | None = None) -> None:
        self.dataset  # noqa: B018 - build it here, before Lightning asks for loaders

    def _loader(self, split: str, shuffle: bool) -> DataLoader:
        window = self.spec.window
        batches = (
            SplitWindows(self.dataset, split, window, self.sensor)
            if shuffle and window
            else SplitBatches(self.dataset, split, self.sensor)
        )
        order = (
            RandomSampler(batches, generator=torch.Generator().manual_seed(self.seed))
            if shuffle
            else SequentialSampler(batches)
        )
        size = self.spec.batch_size
        if window and not shuffle:
            size = max(1, size * window // self.spec.n_steps)
        return DataLoader(
            batches,
            sampler=EpochBatches(order, size, augment=shuffle),
            batch_size=None,
            num_workers=self.spec.num_workers,
            persistent_workers=self.spec.num_workers > 0,
        )

    def train_dataloader(self) -> DataLoader:
        return self._loader("train", shuffle=True)

    def val_dataloader(self) -> DataLoader:
        return self._loader("val", shuffle=False)

    def test_dataloader(self) -> DataLoader:
        return self._loader("test", shuffle=False)
