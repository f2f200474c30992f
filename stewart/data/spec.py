"""The `data` config group and how a dataset is split by trajectory."""

from __future__ import annotations

from dataclasses import dataclass
from typing import ClassVar

import numpy as np

from stewart.core.channels import INPUT_SETS
from stewart.core.sampling import time_grid
from stewart.core.spec import Spec, check_choice, check_integer, check_number
from stewart.core.streams import Stream, generator

SPLITS = ("train", "val", "test")


STORAGES = ("memory", "stream")


@dataclass
class DataSpec(Spec):
    """How much data, how it is sampled, split and served (`data` config group, conf/data/).

    dt in s; `split` the train/val/test fractions by trajectory; `window` None
    for whole trajectories; `burn_in` the first steps of each training window that
    warm a recurrent state up and are left out of the loss (0: none); `inputs` the
    channels a model reads (channels.INPUT_SETS);
    `cache_dir` and `export_dir` None for none.
    """

    group: ClassVar[str] = "data"

    n_trajectories: int
    n_steps: int
    dt: float
    split: tuple[float, float, float]
    batch_size: int
    window: int | None
    burn_in: int
    inputs: str
    storage: str
    chunk_trajectories: int
    num_workers: int
    cache_dir: str | None
    export_dir: str | None

    def check(self) -> None:
        for key, low in (("n_trajectories", 3), ("n_steps", 2), ("batch_size", 1), ("chunk_trajectories", 1)):
            check_integer(f"data.{key}", getattr(self, key), low)
        check_integer("data.num_workers", self.num_workers, 0)
        if self.window is not None:
            check_integer("data.window", self.window, 1)
            if self.window > self.n_steps:
                raise ValueError(f"data.window={self.window} is longer than data.n_steps={self.n_steps}")
            if self.storage != "memory":
                raise ValueError("data.window needs data.storage=memory: windows are cut from materialised samples")
        check_integer("data.burn_in", self.burn_in, 0)
        if self.burn_in and (self.window is None or self.burn_in >= self.window):
            raise ValueError(f"data.burn_in={self.burn_in} needs a data.window longer than it, got {self.window}")
        check_number("data.dt", self.dt, 0.0, strict=True)
        check_choice("data.inputs", self.inputs, tuple(INPUT_SETS))
        check_choice("data.storage", self.storage, STORAGES)
        fractions = np.asarray(self.split, dtype=float)
        if fractions.shape != (3,) or not np.isfinite(fractions).all() or (fractions < 0).any():
            raise ValueError(f"data.split must be 3 non-negative fractions (train, val, test), got {self.split!r}")
        if abs(fractions.sum() - 1.0) > 1e-9:
            raise ValueError(f"data.split must sum to 1, got {self.split} (sum {fractions.sum()})")
        sizes = split_sizes(self.n_trajectories, self.split)
        if min(sizes) < 1:
            raise ValueError(
                f"data.split {self.split} of data.n_trajectories={self.n_trajectories} leaves a split empty: {sizes}"
            )

    @property
    def t(self) -> np.ndarray:
        """Sample times (n_steps,) in s."""
        return time_grid(self.n_steps, self.dt)


def split_sizes(n: int, fractions: tuple[float, float, float]) -> tuple[int, int, int]:
    """Trajectories per split: train and val rounded, test takes the rest."""
    n_train, n_val = round(n * fractions[0]), round(n * fractions[1])
    return n_train, n_val, n - n_train - n_val


def split_indices(n: int, fractions: tuple[float, float, float], seed: int) -> dict[str, np.ndarray]:
    """Disjoint, sorted trajectory indices per split, from a seeded permutation of range(n)."""
    order = generator(seed, Stream.SPLIT).permutation(n)
    n_train, n_val, _ = split_sizes(n, fractions)
    parts = np.split(order, [n_train, n_train + n_val])
    return {name: np.sort(part) for name, part in zip(SPLITS, parts, strict=True)}
