"""Newton-Raphson as a solver: tracking from the previous pose, with exact or causally filtered rates, and its
cold-start statistics."""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numpy as np

from stewart.core import channels
from stewart.core.channels import Motion
from stewart.core.kinematics import (
    NR_MAX_ITER,
    NR_TOL,
    PlatformSpec,
    forward_kinematics,
    inverse_kinematics,
    leg_inputs,
    pose_rates,
)
from stewart.core.sensors import causal_savgol


@dataclass
class NewtonFK:
    """Newton-Raphson tracking (Table 10's set-up): each step starts from the previous pose; exact rates.

    `initial_pose` (6,), or (N, 6) for :meth:`track`, is needed, as for any NR; home if not given.
    """

    platform: PlatformSpec
    initial_pose: np.ndarray | None = None
    tol: float = NR_TOL
    max_iter: int = NR_MAX_ITER

    def _start(self) -> np.ndarray:
        return self.platform.home_pose if self.initial_pose is None else np.asarray(self.initial_pose, dtype=float)

    def stream(self) -> NewtonStepper:
        return NewtonStepper(self.platform, self._start().copy(), self.tol, self.max_iter)

    def track(self, lengths: np.ndarray, length_rates: np.ndarray, length_accels: np.ndarray) -> Motion:
        """Whole sequences (N, T, 6) each: every trajectory tracked step by step from its own previous solution,
        the first step from `initial_pose`; exact rates. Returns pose, rate, acceleration (N, T, 6) each.

        A step where NR does not converge keeps its last iterate, and the next step starts from it.
        """
        legs = leg_inputs(lengths, length_rates, length_accels)
        if legs.ndim != 3:
            raise ValueError(f"track takes (N, T, 6) sequences, got inputs of shape {legs.shape}")
        lengths, length_rates, length_accels = channels.split(legs)
        pose = self.poses(lengths)
        return (pose, *pose_rates(self.platform, pose, length_rates, length_accels))

    def poses(self, lengths: np.ndarray) -> np.ndarray:
        """Poses (N, T, 6) of length sequences (N, T, 6), each step from the previous solution, the first from
        `initial_pose`. A step where NR does not converge keeps its last iterate."""
        return self.solve(lengths)[0]

    def solve(
        self, lengths: np.ndarray, progress: Callable[[int], None] | None = None
    ) -> tuple[np.ndarray, np.ndarray]:
        """:meth:`poses`, and where NR converged (N, T); `progress`, if given, is called with each step done."""
        lengths = np.asarray(lengths, dtype=np.float64)
        pose = np.empty_like(lengths)
        converged = np.empty(lengths.shape[:2], dtype=bool)
        previous = np.broadcast_to(self._start(), pose[:, 0].shape)
        for k in range(pose.shape[1]):
            result = forward_kinematics(self.platform, lengths[:, k], previous, self.tol, self.max_iter)
            previous = pose[:, k] = result.pose
            converged[:, k] = result.converged
            if progress is not None:
                progress(1)
        return pose, converged


# Polynomial orders and windows (samples) NR + a causal Savitzky-Golay filter is tuned over, per (family, sensor):
# the classical bar every learned rate estimate is measured against.
FILTER_ORDERS = (2, 3)


FILTER_WINDOWS = (5, 7, 9, 11, 15, 21, 25, 31, 41, 51, 61, 81, 101, 121)


@dataclass
class FilteredNewtonFK:
    """The estimator a control engineer writes for measured lengths alone: NR tracking of the lengths, and
    pose rate and acceleration from a causal Savitzky-Golay filter (degree `order`, last `window` samples
    at `dt` s) on NR's poses."""

    platform: PlatformSpec
    dt: float
    window: int
    order: int = 2

    def track(self, lengths: np.ndarray, initial_pose: np.ndarray) -> Motion:
        """Length sequences (N, T, 6), NR's first step from `initial_pose` (N, 6) -> pose, rate, acceleration
        (N, T, 6) each, causally."""
        pose = NewtonFK(self.platform, initial_pose=initial_pose).poses(lengths)
        return (pose, *self.rates_of(pose))

    def rates_of(self, pose: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Rate and acceleration (N, T, 6) of pose sequences (N, T, 6), by the causal filter alone."""
        return causal_savgol(pose, self.dt, self.window, self.order)

    @classmethod
    def tuned(
        cls,
        platform: PlatformSpec,
        dt: float,
        lengths: np.ndarray,
        truth: np.ndarray,
        windows: Sequence[int],
        orders: Sequence[int] = (2,),
        skip: int = 0,
    ) -> FilteredNewtonFK:
        """The filter whose (order, window), among `orders` × `windows` (window > order), gives the lowest
        acceleration RMSE against `truth` (N, T, 18) on validation `lengths` (N, T, 6), NR starting from the
        true first poses, leaving out the first `skip` steps (the rates' warm-up, say)."""
        pose = NewtonFK(platform, initial_pose=truth[:, 0, channels.POSE]).poses(lengths)
        return cls.tuned_on_poses(platform, dt, pose, truth, windows, orders, skip)

    @classmethod
    def tuned_on_poses(
        cls,
        platform: PlatformSpec,
        dt: float,
        pose: np.ndarray,
        truth: np.ndarray,
        windows: Sequence[int],
        orders: Sequence[int] = (2,),
        skip: int = 0,
    ) -> FilteredNewtonFK:
        """:meth:`tuned` on NR's poses (N, T, 6) already tracked."""
        accel = truth[:, skip:, channels.ACCELERATION]

        def error(choice: tuple[int, int]) -> float:
            order, window = choice
            return float(np.mean((causal_savgol(pose, dt, window, order)[1][:, skip:] - accel) ** 2))

        order, window = min(((o, w) for o in orders for w in windows if w > o), key=error)
        return cls(platform, dt, window, order)


@dataclass
class NewtonStepper:
    """State: the last pose. ``converged`` and ``iterations`` describe the last step."""

    platform: PlatformSpec
    pose: np.ndarray
    tol: float
    max_iter: int
    converged: bool = True
    iterations: int = 0

    def step(self, lengths: np.ndarray, length_rates: np.ndarray, length_accels: np.ndarray) -> Motion:
        result = forward_kinematics(self.platform, lengths, self.pose, self.tol, self.max_iter)
        self.converged, self.iterations = bool(result.converged), int(result.iterations)
        self.pose = result.pose
        if not self.converged:
            raise ValueError(f"Newton-Raphson did not converge (residual {float(result.residual):.3g} m)")
        rate, accel = pose_rates(self.platform, self.pose, length_rates, length_accels)
        return self.pose.copy(), rate, accel


@dataclass(frozen=True)
class ColdStart:
    """Newton-Raphson started from home on each sample: how often, how fast, and how often wrongly it converges."""

    samples: int
    converged_rate: float
    mean_iterations: float  # over converged samples
    wrong_solution_rate: float  # converged, but to a pose other than the true one (error > `wrong_above`)


def cold_start(
    platform: PlatformSpec,
    poses: np.ndarray,
    tol: float = NR_TOL,
    max_iter: int = NR_MAX_ITER,
    wrong_above: float = 1e-4,
) -> ColdStart:
    """Cold-start statistics of NR from the home pose on true poses (n, 6): it needs no tracking history."""
    result = forward_kinematics(platform, inverse_kinematics(platform, poses), platform.home_pose, tol, max_iter)
    converged = result.converged
    wrong = converged & (np.abs(result.pose - poses).max(axis=-1) > wrong_above)
    n = len(poses)
    return ColdStart(
        samples=n,
        converged_rate=float(converged.mean()),
        mean_iterations=float(result.iterations[converged].mean()) if converged.any() else math.nan,
        wrong_solution_rate=float(wrong.mean()),
    )
