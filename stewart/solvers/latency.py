"""Measuring a solver's streaming step: median and p99 latency of one ``step`` call, side by side."""

from __future__ import annotations

import time
from collections.abc import Callable, Mapping, Sequence
from typing import Any, Protocol

import numpy as np

from stewart.config.schemas import RunSpec
from stewart.core import channels
from stewart.core.trajectories import draw
from stewart.data.samples import samples
from stewart.solvers.learned import LearnedFK


class Stepper(Protocol):
    def step(self, lengths: np.ndarray, length_rates: np.ndarray, length_accels: np.ndarray) -> tuple: ...


def paired_latency_us(
    calls: Sequence[Callable[[Any], object]], steps: Sequence[Sequence[Any]], repeats: int = 5
) -> list[tuple[float, float]]:
    """Median and p99 µs of each of `calls` on its own `steps` (one sequence a call, all as long), the calls taking
    turns step by step, `repeats` times over, each one's state carried along: a machine whose load changes
    while they run slows each alike, so their ratio holds where one measured after the other would not."""
    for call, sequence in zip(calls, steps, strict=True):
        call(sequence[0])  # compile before timing
    times: list[list[int]] = [[] for _ in calls]
    for _ in range(repeats):
        for at in range(len(steps[0])):
            for call, sequence, spent in zip(calls, steps, times, strict=True):
                t0 = time.perf_counter_ns()
                call(sequence[at])
                spent.append(time.perf_counter_ns() - t0)
    return [(float(np.median(t)) / 1e3, float(np.percentile(t, 99)) / 1e3) for t in times]


def call_latency_us(call: Callable[[Any], object], steps: Sequence[Any], repeats: int = 5) -> tuple[float, float]:
    """Median and p99 µs of `call` on each of `steps` in turn, `repeats` times over, its state carried along."""
    return paired_latency_us([call], [steps], repeats)[0]


def stepper_latency_us(
    stepper: Stepper, inputs: np.ndarray, repeats: int = 5, rates: bool = True
) -> tuple[float, float]:
    """Median and p99 µs of one step over a trajectory (T, 18), run `repeats` times, state carried along;
    without `rates`, each step is given the lengths alone."""
    steps = [channels.split(x) if rates else channels.split(x)[:1] for x in inputs]
    return call_latency_us(lambda legs: stepper.step(*legs), steps, repeats)


def step_latency_us(learned: LearnedFK, inputs: np.ndarray, repeats: int = 5) -> tuple[float, float]:
    """Median and p99 µs of one compiled step of a trained network over a trajectory's inputs (T, 18)."""
    return stepper_latency_us(learned.stream(fast=True), inputs, repeats, rates=learned.takes_rates)


def step_latencies(models: Mapping[str, LearnedFK], run: RunSpec) -> dict[str, tuple[float, float]]:
    """Label -> median and p99 µs of one compiled step of each network, measured one after another in this
    process on the same trajectory: trajectory 0 of `run`'s process and seed."""
    params = draw(run.platform, run.trajectory, run.data.n_steps, run.data.dt, run.seed, np.arange(1)).parameters
    inputs = samples(run.platform, run.trajectory, params, run.data.n_steps, run.data.dt)[0][0]
    return {label: step_latency_us(learned, inputs) for label, learned in models.items()}
