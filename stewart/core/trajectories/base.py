"""What every trajectory family shares (:mod:`stewart.core.trajectories`): drawing trajectories inside the
stroke from their own streams, their analytic motion, and the checks of their ranges."""

from __future__ import annotations

import math
from abc import ABC, abstractmethod
from collections.abc import Iterator
from dataclasses import dataclass
from typing import ClassVar

import numpy as np

from stewart.core.channels import Motion
from stewart.core.kinematics import PlatformSpec, inverse_kinematics
from stewart.core.sampling import Draws, Parameters, time_grid, trajectory_stream
from stewart.core.spec import Polymorphic, Spec, check_integer, check_number, is_number

# Bump when a family's sampling scheme changes: it is part of every dataset cache key.
GENERATOR_VERSION = 1


# Candidates drawn per round. The stream is consumed candidate by candidate, so
# this changes speed, not which trajectory is drawn.
_CANDIDATES_PER_ROUND = 16


def draw(
    platform: PlatformSpec, process: TrajectorySpec, n_steps: int, dt: float, seed: int, indices: np.ndarray
) -> Draws:
    """Trajectories `indices` of `process` under `seed`, n_steps × dt s long, every leg inside the stroke at every step.

    Raises ValueError naming the key if the process cannot fill that duration, or
    if a trajectory finds no candidate within the stroke in ``trajectory.max_draws``.
    """
    process.check_duration((n_steps - 1) * dt)
    return process.draw(platform, n_steps, dt, seed, np.asarray(indices, dtype=np.int64))


def motion(platform: PlatformSpec, process: TrajectorySpec, params: Parameters, t: np.ndarray) -> Motion:
    """Pose, pose rate and pose acceleration of each trajectory at times t (T,) s: each (n, T, 6), analytic."""
    return process.motion(platform.home_pose, params, np.ascontiguousarray(t, dtype=np.float64))


@dataclass
class TrajectorySpec(Polymorphic, ABC):
    """A trajectory family (`trajectory` config group, conf/trajectory/): `name` picks the family."""

    group: ClassVar[str] = "trajectory"
    registry: ClassVar[dict[str, type[Polymorphic]]] = {}

    name: str

    def check_duration(self, duration: float) -> None:
        """ValueError naming the key if trajectories `duration` s long cannot hold this family's motion."""

    @abstractmethod
    def draw(self, platform: PlatformSpec, n_steps: int, dt: float, seed: int, indices: np.ndarray) -> Draws:
        """Trajectories `indices` under `seed`, every leg inside the stroke at every step k dt, k < n_steps."""

    @abstractmethod
    def motion(self, home: np.ndarray, params: Parameters, t: np.ndarray) -> Motion:
        """Pose, rate and acceleration (n, T, 6) of each trajectory at times t (T,), about the home pose (6,)."""

    def parts(self, params: Parameters) -> Iterator[tuple[np.ndarray | slice, TrajectorySpec, Parameters]]:
        """(rows, family, their parameters) for each family the trajectories come from: here, one."""
        yield slice(None), self, params


@dataclass
class SampledSpec(TrajectorySpec):
    """A family that draws candidates from uniform numbers and keeps the first inside the stroke."""

    max_draws: int

    def check(self) -> None:
        super().check()
        check_integer("trajectory.max_draws", self.max_draws, 1)

    @abstractmethod
    def unit_shape(self, duration: float) -> tuple[int, ...]:
        """The shape of the uniform [0, 1) numbers one candidate of a `duration` s trajectory takes."""

    @abstractmethod
    def scale(self, unit: np.ndarray, duration: float) -> Parameters:
        """Map uniform draws (..., *unit_shape) onto this family's parameters, leading shape kept."""

    def first_within_stroke(self, platform: PlatformSpec, params: Parameters, n_steps: int, dt: float) -> np.ndarray:
        """Candidates (P, C, …) -> (P,): index of the first candidate whose legs stay in the stroke, or -1.

        Candidate c is evaluated only for the rows that no earlier candidate settled.
        """
        n, count = params[next(iter(params.arrays))].shape[:2]
        accepted = np.full(n, -1, dtype=np.int64)
        t = time_grid(n_steps, dt)
        for c in range(count):
            pending = np.flatnonzero(accepted < 0)
            if not pending.size:
                break
            candidate = Parameters({key: value[pending, c] for key, value in params.arrays.items()})
            pose = self.motion(platform.home_pose, candidate, t)[0]
            inside = ~platform.check_stroke(inverse_kinematics(platform, pose)).any(axis=(1, 2))
            accepted[pending[inside]] = c
        return accepted

    def draw(self, platform: PlatformSpec, n_steps: int, dt: float, seed: int, indices: np.ndarray) -> Draws:
        duration = (n_steps - 1) * dt
        shape = self.unit_shape(duration)
        streams = [trajectory_stream(seed, int(i)) for i in indices]
        chosen = np.empty((len(indices), *shape))
        candidates = np.zeros(len(indices), dtype=np.int64)
        pending = np.arange(len(indices))
        low, high = platform.leg_limits
        drawn = 0
        while pending.size:
            block = min(_CANDIDATES_PER_ROUND, self.max_draws - drawn)
            if block <= 0:
                tried = drawn * pending.size + candidates.sum()
                raise ValueError(
                    f"trajectory.max_draws: trajectory {indices[pending[0]]} found no candidate within the stroke "
                    f"[{low}, {high}] m in {self.max_draws} draws ({pending.size} of {len(indices)} trajectories "
                    f"unfinished, acceptance {(len(indices) - pending.size) / tried:.2%}). Lower the trajectory "
                    "amplitudes, widen platform.stroke or raise trajectory.max_draws."
                )
            unit = np.stack([streams[p].random((block, *shape)) for p in pending])
            accepted = self.first_within_stroke(platform, self.scale(unit, duration), n_steps, dt)
            done = accepted >= 0
            rows = pending[done]
            chosen[rows] = unit[np.flatnonzero(done), accepted[done]]
            candidates[rows] = drawn + accepted[done] + 1
            pending = pending[~done]
            drawn += block
        return Draws(self.scale(chosen, duration), candidates)


def check_ranges(spec: Spec, keys: tuple[str, ...], minimum: float | None = None) -> None:
    """ValueError naming the key unless each of `keys` is [min, max], finite, min ≤ max, min ≥ `minimum`."""
    for key in keys:
        value = getattr(spec, key)
        if not (isinstance(value, tuple) and len(value) == 2 and all(map(is_number, value))):
            raise ValueError(f"trajectory.{key} must be [min, max], two finite numbers, got {value!r}")
        if value[0] > value[1]:
            raise ValueError(f"trajectory.{key}: min {value[0]} > max {value[1]}")
        if minimum is not None and value[0] < minimum:
            raise ValueError(f"trajectory.{key} must not be below {minimum}, got {value}")


def pose_bounds(position: tuple[float, float], attitude_deg: tuple[float, float]) -> tuple[np.ndarray, np.ndarray]:
    """Per-DOF [low, high] of a quantity given for positions (m) and attitudes (deg), attitudes in rad."""
    low = np.array([position[0]] * 3 + [math.radians(attitude_deg[0])] * 3)
    high = np.array([position[1]] * 3 + [math.radians(attitude_deg[1])] * 3)
    return low, high


def check_members(members: dict[str, TrajectorySpec], weights: dict[str, float]) -> None:
    """ValueError naming the key unless a composite family has members, one weight each, none negative, and a
    positive sum."""
    if not members:
        raise ValueError("trajectory.members must name at least one family")
    if set(weights) != set(members):
        raise ValueError(
            f"trajectory.weights must give one weight a member: members {sorted(members)}, weights {sorted(weights)}"
        )
    for key, weight in weights.items():
        check_number(f"trajectory.weights.{key}", weight, 0.0)
    if not sum(weights.values()) > 0:
        raise ValueError(f"trajectory.weights must sum to a positive number, got {dict(weights)}")
