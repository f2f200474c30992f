"""What the rate estimator after NR costs, for ``rate_gate.md``: its compiled step beside NR's, and
``stewart-fk``'s wall time on a FK_ROWS-row log as a user runs it (docs/evaluation.md, "Where learning pays")."""

from __future__ import annotations

import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pandas as pd

from stewart.config.compose import compose
from stewart.core import channels
from stewart.core.kinematics import PlatformSpec, inverse_kinematics
from stewart.core.rate_gate import RateGate
from stewart.data.suite import family_set, measured
from stewart.solvers.latency import paired_latency_us
from stewart.solvers.newton import NewtonFK
from stewart.solvers.rate_scores import nr_part, suite_spec

FK_ROWS, FK_SECONDS = 1000, 2.0  # stewart-fk's goal: this many rows in at most this wall time


def step_cost(estimator: RateGate, platform: PlatformSpec) -> pd.DataFrame:
    """The estimator's compiled step and NR's step, median and p99 µs, measured now taking turns step by step
    (:func:`~stewart.solvers.latency.paired_latency_us`) over NR's poses of the first sine trajectory of the
    generalization suite."""
    suite = suite_spec("generalization")
    poses, _ = nr_part(platform, suite, "sine", "encoder_10um", "scored")
    lengths = inverse_kinematics(platform, poses[0])
    nr = NewtonFK(platform, initial_pose=poses[0, 0]).stream()
    zeros = np.zeros(6)
    names = ["Newton-Raphson (previous pose)", f"rate estimator ({step_parts(estimator)})"]
    calls = [lambda legs: nr.step(legs, zeros, zeros), estimator.stepper().push]
    measured = paired_latency_us(calls, [list(lengths), list(poses[0])])
    rows = [{"step": n, "median (µs)": m, "p99 (µs)": p} for n, (m, p) in zip(names, measured, strict=True)]
    table = pd.DataFrame(rows)
    table["/ NR"] = table["median (µs)"] / table["median (µs)"].iloc[0]
    return table


def step_parts(estimator: RateGate) -> str:
    """What one step of `estimator` runs: the bank, the memory, the gate and, if it has one, the correction."""
    return "bank + memory + gate" + (" + correction" if estimator.correction_window else "")


def fk_wall_seconds(folder: Path, repeats: int = 3) -> float:
    """Median wall seconds of ``stewart-fk`` on a FK_ROWS-row 10 µm log in a fresh interpreter, as a user runs
    it: NR plus the shipped estimator, imports included."""
    platform = PlatformSpec.from_config(compose(["platform=paper"]).platform)
    suite = suite_spec("generalization")
    inputs = family_set(platform, suite, "sine", "scored")[0][0, :FK_ROWS]
    lengths = measured(suite, "sine", "encoder_10um", inputs[None])[0, :, channels.POSE]
    log = pd.DataFrame(lengths, columns=list(channels.INPUT_NAMES[channels.POSE]))
    log.insert(0, "t", np.arange(len(log)) * suite.dt)
    log.to_csv(folder / "legs.csv", index=False)
    command = [sys.executable, "-m", "stewart.commands.fk", f"input={folder / 'legs.csv'}", f"out={folder / 'o.csv'}"]
    times = []
    for _ in range(repeats):
        started = time.perf_counter()
        subprocess.run(command, check=True, capture_output=True, timeout=300)
        times.append(time.perf_counter() - started)
    return float(np.median(times))
