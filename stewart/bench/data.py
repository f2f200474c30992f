"""The data benchmark: time, steps/s and peak memory of generating one dataset (``stewart-benchmark data``)."""

from __future__ import annotations

import resource
import time
from collections.abc import Sequence
from dataclasses import replace

from stewart.bench.table import Row
from stewart.config.compose import compose
from stewart.config.schemas import RunSpec
from stewart.data.dataset import build_dataset


def data_rows(overrides: Sequence[str]) -> list[Row]:
    """Generate a dataset once, uncached, and report its time, throughput and the process's peak memory."""
    run = RunSpec.from_config(compose([*overrides, "data.cache_dir=null"]))
    platform, process, spec = run.platform, run.trajectory, run.data
    build_dataset(platform, process, replace(spec, n_trajectories=10, window=None), run.seed)  # compile
    start = time.perf_counter()
    dataset = build_dataset(platform, process, spec, run.seed)
    elapsed = time.perf_counter() - start
    steps = spec.n_trajectories * spec.n_steps
    peak_gib = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 2**20  # KiB on Linux
    what = f"{spec.n_trajectories:,} trajectories × {spec.n_steps} steps, storage {spec.storage}"
    return [
        Row(f"generate {what}", "s", elapsed, f"{steps:.3g} steps", "≤ 60 for 1e8 steps"),
        Row("throughput", "steps/s", steps / elapsed, "draw with stroke rejection, samples, channel ranges", ""),
        Row("stroke-limit acceptance", "fraction", dataset.acceptance_rate, "", "about 0.28"),
        Row("peak RSS of the process", "GiB", peak_gib, "includes the torch import", "≤ 2"),
    ]
