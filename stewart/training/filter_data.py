"""What a learned pose filter trains on: NR's poses of a split's lengths as the run's sensor reads them (NR
started from each trajectory's true first pose), and the exact pose rates and accelerations as targets. The
training split's noise is fresh every epoch (the loader is rebuilt each epoch); validation's is fixed."""

from __future__ import annotations

import lightning as L
import numpy as np
import torch
from torch.utils.data import BatchSampler, DataLoader, RandomSampler, SequentialSampler, TensorDataset

from stewart.config.schemas import RunSpec
from stewart.core import channels
from stewart.core.window_filter import group_scale
from stewart.data.dataset import Dataset
from stewart.model.pose_filters import increments
from stewart.solvers.newton import NewtonFK

RATES = slice(channels.RATE.start, channels.ACCELERATION.stop)  # the 12 targets: pose rates, then accelerations


def split_scale(dataset: Dataset, split: str, truth: np.ndarray) -> np.ndarray:
    """What a split's errors are divided by, (N, 12): the spread of each target over the trajectories of the same
    member family of a mixture (:func:`group_scale`), or over them all."""
    member = dataset.parameters.arrays.get("member")
    return group_scale(truth[..., RATES], None if member is None else member[dataset.splits[split]])


def nr_poses(spec: RunSpec, dataset: Dataset, split: str, epoch: int | None) -> tuple[np.ndarray, np.ndarray]:
    """NR's poses (N, T, 6) of a split's lengths read through the run's sensor (the noise of `epoch`, or the
    fixed noise with None), from the true first poses; and the exact targets (N, T, 18)."""
    inputs, truth = dataset.read(dataset.splits[split], spec.sensor, epoch)
    start = truth[:, 0, channels.POSE]
    return NewtonFK(spec.platform, initial_pose=start).poses(inputs[..., channels.POSE]), truth


class WindowBatches(torch.utils.data.Dataset):
    """Every full window of pose sequences (N, T, 6), served a batch of positions at a time: offsets from the
    newest pose (B, 6, W) float32 (differenced in float64: the encoder's micrometres on metres), the exact
    rates and accelerations at the newest (B, 12), and their sequence's `scale` (N, 12) row, what the errors
    are divided by."""

    def __init__(self, poses: np.ndarray, targets: np.ndarray, scale: np.ndarray, window: int) -> None:
        self.poses, self.targets, self.window = torch.from_numpy(poses), torch.from_numpy(targets), window
        self.scale = torch.from_numpy(scale).float()
        self.per_sequence = poses.shape[1] - window + 1

    def __len__(self) -> int:
        return self.poses.shape[0] * self.per_sequence

    def locate(self, positions: list[int]) -> tuple[torch.Tensor, torch.Tensor]:
        """Each position's sequence and the step of its window's newest pose (B,), (B,)."""
        position = torch.as_tensor(positions)
        return position // self.per_sequence, position % self.per_sequence + self.window - 1

    def __getitem__(self, positions: list[int]) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor]:
        sequence, end = self.locate(positions)
        steps = end[:, None] - torch.arange(self.window - 1, -1, -1)
        full = self.poses[sequence[:, None], steps]  # (B, W, 6)
        offsets = (full - full[:, -1:]).transpose(1, 2).float()
        return offsets, self.targets[sequence, end].float(), self.scale[sequence]


def batch_loader(data: torch.utils.data.Dataset, batch_size: int, shuffle: bool) -> DataLoader:
    """A loader that hands `data` (one served a batch of positions at a time) `batch_size` positions at once, in
    random order with `shuffle`, else in order."""
    order = RandomSampler(data) if shuffle else SequentialSampler(data)
    return DataLoader(data, sampler=BatchSampler(order, batch_size, drop_last=False), batch_size=None)


class PoseFilterData(L.LightningDataModule):
    """A run's training and validation splits for a pose filter: windows of `window` poses, `batch_size` a batch,
    or with `window` None whole sequences of pose increments, `batch_size` trajectories a batch; each with its
    targets and what its errors are divided by (:func:`split_scale`: each family of a mixture weighs alike)."""

    def __init__(self, spec: RunSpec, dataset: Dataset, window: int | None, batch_size: int) -> None:
        super().__init__()
        self.spec, self.dataset, self.window, self.batch_size = spec, dataset, window, batch_size
        self._validation: DataLoader | None = None

    def _loader(self, split: str, epoch: int | None) -> DataLoader:
        poses, truth = nr_poses(self.spec, self.dataset, split, epoch)
        targets, scale = truth[..., RATES], split_scale(self.dataset, split, truth)
        if self.window is None:
            data = TensorDataset(*(torch.from_numpy(x).float() for x in (increments(poses), targets, scale[:, None])))
            return DataLoader(data, batch_size=self.batch_size, shuffle=epoch is not None)
        return batch_loader(WindowBatches(poses, targets, scale, self.window), self.batch_size, epoch is not None)

    def train_dataloader(self) -> DataLoader:
        return self._loader("train", self.trainer.current_epoch if self.trainer else 0)

    def val_dataloader(self) -> DataLoader:
        if self._validation is None:  # fixed noise: the same loader every epoch
            self._validation = self._loader("val", None)
        return self._validation
