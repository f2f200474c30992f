"""Trajectory parameters as drawn, the draws' acceptance, and the time grid every sample lies on."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from stewart.core.streams import Stream, generator


@dataclass(frozen=True, eq=False)
class Parameters:
    """Parameters of n trajectories of one family: named float arrays, trajectory i at row i of each."""

    arrays: dict[str, np.ndarray]

    def __len__(self) -> int:
        return next(iter(self.arrays.values())).shape[0]

    def __getitem__(self, key: str) -> np.ndarray:
        return self.arrays[key]

    def take(self, rows: np.ndarray | slice) -> Parameters:
        """The trajectories at `rows`, as contiguous arrays."""
        return Parameters({key: np.ascontiguousarray(value[rows]) for key, value in self.arrays.items()})

    @classmethod
    def concatenate(cls, parts: list[Parameters]) -> Parameters:
        """The trajectories of `parts`, one after the other."""
        return cls({key: np.concatenate([p[key] for p in parts]) for key in parts[0].arrays})


@dataclass(frozen=True, eq=False)
class Draws:
    """Accepted trajectories and how many candidates each took (acceptance rate = n / sum)."""

    parameters: Parameters
    candidates: np.ndarray  # (n,) int, ≥ 1

    @property
    def acceptance_rate(self) -> float:
        return len(self.parameters) / float(self.candidates.sum())


# How far two sample intervals may differ and still be one: a logger's clock written to a few digits, or a log's
# steps against its median, or a log's against an estimator's (relative).
DT_RTOL = 1e-3


def time_grid(n_steps: int, dt: float) -> np.ndarray:
    """Sample times 0, dt, …, (n_steps - 1) dt in s, (n_steps,)."""
    return np.arange(n_steps) * dt


def trajectory_stream(seed: int, index: int) -> np.random.Generator:
    """The random stream of trajectory `index` under `seed`: independent of every other index."""
    return generator(seed, Stream.TRAJECTORY, index)
