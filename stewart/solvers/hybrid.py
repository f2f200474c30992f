"""The hybrid solver: a network's estimate refined by a few Newton-Raphson iterations, falling back to the
estimate where NR fails."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from stewart.core.channels import Motion
from stewart.core.kinematics import (
    FKResult,
    PlatformSpec,
    forward_kinematics,
    pose_rates,
)
from stewart.solvers.learned import FastStepper, LearnedFK


@dataclass
class HybridFK:
    """The learned estimate seeds a few Newton-Raphson iterations, then exact rates: no initial value, exact.

    The pose rates are the exact ones of the refined pose and the leg rates, unless `learned_rates`: leg
    rates estimated from measured lengths make "exact" pose rates no better than their estimate, and the
    network's own rates may be better. A model on the lengths alone is given no leg rates, so its own rates
    stand. If NR does not converge within `max_iter`, the step falls back to the learned estimate and
    ``fallback`` says so.
    """

    learned: LearnedFK
    tol: float = 1e-9
    max_iter: int = 3
    learned_rates: bool = False

    def stream(self) -> HybridStepper:
        stepper = self.learned.stream(fast=True)
        return HybridStepper(self.learned.platform, stepper, self.tol, self.max_iter, self.learned_rates)

    def refine(self, lengths: np.ndarray, estimate: np.ndarray) -> FKResult:
        """NR from the learned pose `estimate` (…, 6) towards `lengths` (…, 6), at most `max_iter` iterations."""
        return forward_kinematics(self.learned.platform, lengths, estimate, self.tol, self.max_iter)

    def predict(
        self, lengths: np.ndarray, length_rates: np.ndarray | None = None, length_accels: np.ndarray | None = None
    ) -> Motion:
        """Whole sequences (N, T, 6) each: the learned estimate refined by NR, with exact rates where NR
        converged and the learned answer where it did not (as the stepper's fallback)."""
        return self.solve(lengths, length_rates, length_accels)[0]

    def solve(
        self, lengths: np.ndarray, length_rates: np.ndarray | None = None, length_accels: np.ndarray | None = None
    ) -> tuple[Motion, np.ndarray]:
        """:meth:`predict`, and where NR converged (N, T): elsewhere the step fell back to the learned answer."""
        learned = self.learned.predict(lengths, length_rates, length_accels)
        result = self.refine(lengths, learned[0])
        ok = result.converged[..., None]
        pose = np.where(ok, result.pose, learned[0])
        rate, accel = _rates(self.learned.platform, pose, length_rates, length_accels, learned, self.learned_rates)
        return (pose, np.where(ok, rate, learned[1]), np.where(ok, accel, learned[2])), result.converged


def _rates(
    platform: PlatformSpec,
    pose: np.ndarray,
    rates: np.ndarray | None,
    accels: np.ndarray | None,
    learned: Motion,
    keep: bool,
) -> tuple[np.ndarray, np.ndarray]:
    """The exact pose rates of `pose` and the leg rates, or (`keep`, or without leg rates) the `learned`
    estimate's."""
    if keep or rates is None or accels is None:
        return learned[1], learned[2]
    return pose_rates(platform, pose, rates, accels)


@dataclass
class HybridStepper:
    """State: the learned stepper's. ``fallback`` and ``iterations`` describe the last step."""

    platform: PlatformSpec
    learned: FastStepper
    tol: float
    max_iter: int
    learned_rates: bool
    fallback: bool = False
    iterations: int = 0

    def step(
        self, lengths: np.ndarray, length_rates: np.ndarray | None = None, length_accels: np.ndarray | None = None
    ) -> Motion:
        estimate = self.learned.step(lengths, length_rates, length_accels)
        result = forward_kinematics(self.platform, lengths, estimate[0], self.tol, self.max_iter)
        self.iterations = int(result.iterations)
        self.fallback = not bool(result.converged)
        if self.fallback:
            return estimate
        return result.pose, *_rates(
            self.platform, result.pose, length_rates, length_accels, estimate, self.learned_rates
        )
