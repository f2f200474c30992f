"""The kinematics benchmark: tracking NR one step at a time (ours against a naive NR), batched NR, and IK with leg
rates (``stewart-benchmark kinematics``)."""

from __future__ import annotations

import time
from collections.abc import Callable

import numpy as np

from stewart.bench.table import Row, median_seconds
from stewart.config.schemas import RunSpec
from stewart.core.kinematics import (
    NR_MAX_ITER,
    NR_TOL,
    PlatformSpec,
    forward_kinematics,
    inverse_kinematics,
    leg_rates,
)
from stewart.core.paper import TABLE_10_MS
from stewart.core.sampling import time_grid
from stewart.core.trajectories import draw, motion

PAPER_NR_STEP_MS = TABLE_10_MS["newton_raphson"]  # previous pose as initial value


def naive_newton_raphson(
    platform: PlatformSpec, lengths: np.ndarray, initial: np.ndarray, tol: float = NR_TOL, max_iter: int = NR_MAX_ITER
) -> np.ndarray:
    """The first NR anyone writes: forward-difference Jacobian, np.linalg.solve, one pose (6,)."""
    q = initial.copy()
    for _ in range(max_iter):
        residual = inverse_kinematics(platform, q) - lengths
        if np.abs(residual).max() <= tol:
            break
        h = 1e-7
        jac = np.stack([(inverse_kinematics(platform, q + h * e) - lengths - residual) / h for e in np.eye(6)], axis=1)
        q = q - np.linalg.solve(jac, residual)
    return q


def _per_call_us(
    solve: Callable[[np.ndarray, np.ndarray], np.ndarray], lengths: np.ndarray, start: np.ndarray, repeats: int
) -> float:
    """Median µs of one solve while tracking: each step starts from the previous solution."""
    samples = []
    for _ in range(repeats):
        previous = start
        for target in lengths:
            t0 = time.perf_counter_ns()
            previous = solve(target, previous)
            samples.append(time.perf_counter_ns() - t0)
    return float(np.median(samples)) / 1e3


def benchmark_motion(run: RunSpec, first: int, n_paths: int, n_steps: int) -> tuple[np.ndarray, ...]:
    """Pose, rate and acceleration (n_paths, n_steps, 6) of trajectories first … first + n_paths - 1.

    Drawn from the run's trajectory process at its Δt (``data.dt``) and seed, as its dataset's are.
    """
    indices = np.arange(first, first + n_paths)
    params = draw(run.platform, run.trajectory, n_steps, run.data.dt, run.seed, indices).parameters
    return motion(run.platform, run.trajectory, params, time_grid(n_steps, run.data.dt))


def kinematics_rows(run: RunSpec, steps: int, batch: int, repeats: int) -> list[Row]:
    """Time tracking NR at batch 1 (ours vs naive), batched NR, and IK + leg rates, on the run's trajectories.

    The batch is `batch` steps of whole ``data.n_steps``-step trajectories, each solved from the previous step's pose.
    """
    platform = run.platform
    poses = benchmark_motion(run, 0, 1, steps + 1)[0][0]
    lengths = inverse_kinematics(platform, poses)

    def ours(target: np.ndarray, previous: np.ndarray) -> np.ndarray:
        return forward_kinematics(platform, target, previous).pose

    def naive(target: np.ndarray, previous: np.ndarray) -> np.ndarray:
        return naive_newton_raphson(platform, target, previous)

    ours(lengths[1], poses[0])  # compile before timing
    ours_us = _per_call_us(ours, lengths[1:], poses[0], repeats)
    naive_us = _per_call_us(naive, lengths[1:], poses[0], max(1, repeats // 3))
    tracked = forward_kinematics(platform, lengths[1:], poses[:-1])

    n_paths = max(1, batch // (run.data.n_steps - 1))
    q, qd, qdd = benchmark_motion(run, 1, n_paths, run.data.n_steps)

    def steps_of(x: np.ndarray) -> np.ndarray:
        return np.ascontiguousarray(x.reshape(-1, 6)[:batch])

    q_before = steps_of(q[:, :-1])  # each solve starts from the step before
    q_now, qd_now, qdd_now = steps_of(q[:, 1:]), steps_of(qd[:, 1:]), steps_of(qdd[:, 1:])
    batch = len(q_now)
    l_now = inverse_kinematics(platform, q_now)
    nr_s = median_seconds(lambda: forward_kinematics(platform, l_now, q_before), repeats)
    ik_s = median_seconds(lambda: inverse_kinematics(platform, q_now), repeats)
    rates_s = median_seconds(lambda: leg_rates(platform, q_now, qd_now, qdd_now), repeats)

    return [
        Row(
            f"NR solve while tracking, batch 1, tol {NR_TOL:g}",
            "µs/solve",
            ours_us,
            f"naive numpy NR (FD Jacobian) {naive_us:.0f} µs: {naive_us / ours_us:.1f}× slower; "
            f"paper {PAPER_NR_STEP_MS} ms: {PAPER_NR_STEP_MS * 1e3 / ours_us:.0f}× slower",
            "≤ 20",
        ),
        Row(
            "NR iterations a step while tracking",
            "mean (max)",
            float(tracked.iterations.mean()),
            f"max {tracked.iterations.max()}, all converged: {bool(tracked.converged.all())}",
            "≤ 3",
        ),
        Row(f"batched NR while tracking, batch {batch:,}", "solves/s", batch / nr_s, "", "≥ 1e6"),
        Row(f"IK + analytic leg rates, batch {batch:,}", "poses/s", batch / rates_s, "", "≥ 5e6"),
        Row(f"IK only, batch {batch:,}", "poses/s", batch / ik_s, "", ""),
    ]
