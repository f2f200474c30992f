"""The filter benchmark: NR on encoder lengths, its pose error, and differenced against filtered rates
(``stewart-benchmark filters``)."""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import replace

import numpy as np

from stewart.bench.table import Row
from stewart.config.schemas import RunSpec
from stewart.core import channels
from stewart.core.sensors import EncoderSpec, backward_differences
from stewart.core.trajectories import draw
from stewart.data.samples import samples
from stewart.solvers.newton import FILTER_ORDERS, FILTER_WINDOWS, FilteredNewtonFK


def filter_rows(run: RunSpec, resolutions_um: Sequence[float], n: int = 20) -> list[Row]:
    """NR on the lengths of `n` trajectories of the run's process read by its encoder (``sensor=encoder``) at each
    resolution: position error, and linear acceleration RMSE (after the rates' warm-up) with backward
    differences and with a causal Savitzky-Golay filter tuned on `n` other trajectories."""
    if not isinstance(run.sensor, EncoderSpec):
        raise ValueError(f"sensor: the filter benchmark reads lengths with an encoder, got {run.sensor.name!r}")
    platform, dt, steps = run.platform, run.data.dt, run.data.n_steps

    def trajectories(first: int) -> tuple[np.ndarray, np.ndarray]:
        params = draw(platform, run.trajectory, steps, dt, run.seed, np.arange(first, first + n)).parameters
        return samples(platform, run.trajectory, params, steps, dt)

    (val_inputs, val_truth), (inputs, truth) = trajectories(0), trajectories(n)
    warm = run.eval.first_step(channels.RATE.start, dt)
    rows = []
    for resolution in resolutions_um:
        encoder = replace(run.sensor, resolution_um=resolution)
        val_lengths = encoder.measure(channels.split(val_inputs), dt, np.random.default_rng(1))[0]
        lengths = encoder.measure(channels.split(inputs), dt, np.random.default_rng(2))[0]
        tuned = FilteredNewtonFK.tuned(platform, dt, val_lengths, val_truth, FILTER_WINDOWS, FILTER_ORDERS, warm)
        pose, _, accel = tuned.track(lengths, truth[:, 0, channels.POSE])
        exact = truth[:, warm:, channels.ACCELERATION][..., channels.POSITION]  # ax, ay, az: one unit, m/s²
        differenced = backward_differences(pose, dt)[1][:, warm:, channels.POSITION]
        position = np.sqrt(np.mean((pose - truth[..., channels.POSE])[:, warm:, channels.POSITION] ** 2))
        rows += [
            Row(f"NR position error, {resolution:g} µm encoder", "µm RMSE", position * 1e6, "", ""),
            Row(f"NR + backward differences, {resolution:g} µm", "mm/s² RMSE", _rms(differenced - exact) * 1e3, "", ""),
            Row(
                f"NR + causal Savitzky-Golay, {resolution:g} µm",
                "mm/s² RMSE",
                _rms(accel[:, warm:, channels.POSITION] - exact) * 1e3,
                f"order {tuned.order}, window {tuned.window}, tuned on {n} other trajectories",
                "",
            ),
        ]
    return rows


def _rms(x: np.ndarray) -> float:
    return float(np.sqrt(np.mean(x**2)))
