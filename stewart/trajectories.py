"""Random sinusoidal pose trajectories with analytic derivatives (docs/spec.md, "Training data").

Each of the 6 DOFs is the home pose plus a sum of K sinusoids A sin(2π f t + φ).
A trajectory that drives any leg outside the stroke at any time step is
rejected and redrawn. Trajectory i depends only on (seed, i): its candidates
come from its own random stream, so it is the same whatever the total count,
batch or chunk it is generated in.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import ClassVar

import numpy as np

from stewart import _trajectories_jit as jit
from stewart._parallel import run_rows
from stewart.config import Spec, check_integer, is_number
from stewart.kinematics import PlatformSpec

# Bump when the sampling scheme changes: it is part of every dataset cache key.
GENERATOR_VERSION = 1
# spawn_key namespace of the trajectory streams; other consumers of the seed use others.
_TRAJECTORY_STREAM = 0
# Candidates drawn per round. The stream is consumed candidate by candidate, so
# this changes speed, not which trajectory is drawn.
_CANDIDATES_PER_ROUND = 16


@dataclass
class TrajectorySpec(Spec):
    """The random process of trajectories (`trajectory` config group, conf/trajectory/sine.yaml).

    Ranges are [min, max], drawn uniformly: amplitudes in m and deg, frequencies in Hz, phases in deg.
    """

    group: ClassVar[str] = "trajectory"

    components: int
    position_amplitude: tuple[float, float]
    attitude_amplitude_deg: tuple[float, float]
    frequency_hz: tuple[float, float]
    phase_deg: tuple[float, float]
    max_draws: int

    def check(self) -> None:
        for key in ("components", "max_draws"):
            check_integer(f"trajectory.{key}", getattr(self, key), 1)
        for key in ("position_amplitude", "attitude_amplitude_deg", "frequency_hz", "phase_deg"):
            value = getattr(self, key)
            if not (isinstance(value, tuple) and len(value) == 2 and all(map(is_number, value))):
                raise ValueError(f"trajectory.{key} must be [min, max], two finite numbers, got {value!r}")
            if value[0] > value[1]:
                raise ValueError(f"trajectory.{key}: min {value[0]} > max {value[1]}")
        for key in ("position_amplitude", "attitude_amplitude_deg"):
            if getattr(self, key)[0] < 0:
                raise ValueError(f"trajectory.{key} must not be negative, got {getattr(self, key)}")
        if self.frequency_hz[0] <= 0:
            raise ValueError(f"trajectory.frequency_hz must be positive, got {self.frequency_hz}")

    def scale(self, unit: np.ndarray) -> SineParameters:
        """Map uniform [0, 1) draws (..., 3, K, 6) of (amplitude, frequency, phase) onto this process."""
        low = np.array([*[self.position_amplitude[0]] * 3, *np.deg2rad([self.attitude_amplitude_deg[0]] * 3)])
        high = np.array([*[self.position_amplitude[1]] * 3, *np.deg2rad([self.attitude_amplitude_deg[1]] * 3)])
        f_lo, f_hi = self.frequency_hz
        p_lo, p_hi = np.deg2rad(self.phase_deg)
        return SineParameters(
            amplitude=low + (high - low) * unit[..., 0, :, :],
            omega=2 * np.pi * (f_lo + (f_hi - f_lo) * unit[..., 1, :, :]),
            phase=p_lo + (p_hi - p_lo) * unit[..., 2, :, :],
        )


@dataclass(frozen=True, eq=False)
class SineParameters:
    """Parameters of n trajectories, each (n, K, 6): amplitude (m, rad), omega = 2πf (rad/s), phase (rad)."""

    amplitude: np.ndarray
    omega: np.ndarray
    phase: np.ndarray

    def __len__(self) -> int:
        return self.amplitude.shape[0]

    def take(self, rows: np.ndarray | slice) -> SineParameters:
        """The trajectories at `rows`, as contiguous arrays."""
        return SineParameters(*(np.ascontiguousarray(a[rows]) for a in (self.amplitude, self.omega, self.phase)))

    def stacked(self) -> np.ndarray:
        """(n, 3, K, 6): amplitude, omega, phase, for storage."""
        return np.stack([self.amplitude, self.omega, self.phase], axis=1)

    @classmethod
    def from_stacked(cls, stacked: np.ndarray) -> SineParameters:
        """Inverse of :meth:`stacked`."""
        return cls(*(np.ascontiguousarray(stacked[:, k]) for k in range(3)))


@dataclass(frozen=True, eq=False)
class Draws:
    """Accepted trajectories and how many candidates each took (acceptance rate = n / sum)."""

    parameters: SineParameters
    candidates: np.ndarray  # (n,) int, ≥ 1

    @property
    def acceptance_rate(self) -> float:
        return len(self.parameters) / float(self.candidates.sum())


def time_grid(n_steps: int, dt: float) -> np.ndarray:
    """Sample times 0, dt, …, (n_steps - 1) dt in s, (n_steps,)."""
    return np.arange(n_steps) * dt


def trajectory_stream(seed: int, index: int) -> np.random.Generator:
    """The random stream of trajectory `index` under `seed`: independent of every other index."""
    return np.random.default_rng(np.random.SeedSequence(seed, spawn_key=(_TRAJECTORY_STREAM, index)))


def draw(
    platform: PlatformSpec, process: TrajectorySpec, n_steps: int, dt: float, seed: int, indices: np.ndarray
) -> Draws:
    """Rejection-sample the trajectories `indices` of stream `seed`: every leg inside the stroke at every step.

    Trajectory i takes the first candidate of its own stream whose legs stay in
    ``platform.leg_limits`` at all times. Raises ValueError naming
    ``trajectory.max_draws`` if a trajectory finds none within that many.
    """
    indices = np.asarray(indices, dtype=np.int64)
    k = process.components
    streams = [trajectory_stream(seed, int(i)) for i in indices]
    chosen = np.empty((len(indices), 3, k, 6))
    candidates = np.zeros(len(indices), dtype=np.int64)
    pending = np.arange(len(indices))
    low, high = platform.leg_limits
    drawn = 0
    while pending.size:
        block = min(_CANDIDATES_PER_ROUND, process.max_draws - drawn)
        if block <= 0:
            tried = drawn * pending.size + candidates.sum()
            raise ValueError(
                f"trajectory.max_draws: trajectory {indices[pending[0]]} found no candidate within the stroke "
                f"[{low}, {high}] m in {process.max_draws} draws ({pending.size} of {len(indices)} trajectories "
                f"unfinished, acceptance {(len(indices) - pending.size) / tried:.2%}). Lower the trajectory "
                "amplitudes, widen platform.stroke or raise trajectory.max_draws."
            )
        unit = np.stack([streams[p].random((block, 3, k, 6)) for p in pending])
        params = process.scale(unit)
        accepted = np.empty(pending.size, dtype=np.int64)
        run_rows(
            jit.first_within_stroke_kernel,
            (params.amplitude, params.omega, params.phase, accepted),
            platform.home_pose,
            float(dt),
            int(n_steps),
            platform.base_joints,
            platform.platform_joints,
            low,
            high,
            min_rows=1,
        )
        done = accepted >= 0
        rows = pending[done]
        chosen[rows] = unit[np.flatnonzero(done), accepted[done]]
        candidates[rows] = drawn + accepted[done] + 1
        pending = pending[~done]
        drawn += block
    return Draws(process.scale(chosen), candidates)


def motion(platform: PlatformSpec, params: SineParameters, t: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Pose, pose rate and pose acceleration of each trajectory at times t: each (n, T, 6), analytic."""
    n, steps = len(params), t.shape[0]
    pose, rate, accel = (np.empty((n, steps, 6)) for _ in range(3))
    run_rows(
        jit.sine_motion_kernel,
        (params.amplitude, params.omega, params.phase, pose, rate, accel),
        platform.home_pose,
        np.ascontiguousarray(t, dtype=np.float64),
        min_rows=8,
    )
    return pose, rate, accel
