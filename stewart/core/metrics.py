"""Accuracy metrics (docs/spec.md, "Metrics"): MSE, RMSE, Max Error, phase delay and the grades of Tables 5 and 6.

Numpy and pandas, no torch. Sequences are (N, T, 18) arrays of targets in SI
units, in the channel order of :mod:`stewart.core.channels`. Tables report positions in m
and angles in degrees, as the paper's do.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import ClassVar

import numpy as np
import pandas as pd

from stewart.core.channels import ANGULAR_TARGETS, POSE, POSITION, TARGET_GROUPS, TARGET_NAMES, TARGET_UNITS
from stewart.core.spec import Spec, check_integer, check_number

TABLE_UNITS = tuple(unit.replace("rad", "deg") for unit in TARGET_UNITS)


# Tables 5 and 6: upper bounds of excellent, good and fair; above the last is poor.
_GRADE_BOUNDS = {
    "position": {"rmse": (0.005, 0.012, 0.025), "max_error": (0.010, 0.025, 0.050)},  # m
    "attitude": {"rmse": (0.05, 0.15, 0.35), "max_error": (0.1, 0.3, 0.7)},  # deg
    "velocity": {"rmse": (0.004, 0.010, 0.020), "max_error": (0.008, 0.020, 0.040)},  # m/s
    "acceleration": {"rmse": (0.003, 0.008, 0.015), "max_error": (0.006, 0.015, 0.030)},  # m/s²
}


GRADES = ("excellent", "good", "fair", "poor")


_QUANTITY = {
    **dict.fromkeys(("x", "y", "z", "position"), "position"),
    **dict.fromkeys(("roll", "pitch", "yaw"), "attitude"),
    **dict.fromkeys(("vx", "vy", "vz"), "velocity"),
    **dict.fromkeys(("ax", "ay", "az"), "acceleration"),
}


@dataclass
class EvalSpec(Spec):
    """The test protocol (`eval` config group, conf/eval/paper.yaml): warm-ups and lag in s."""

    group: ClassVar[str] = "eval"

    warmup_pose_s: float
    warmup_rates_s: float
    max_lag_s: float
    figure_trajectory: int
    figures: bool  # whether a training draws its Figures 5-7 into its run
    # Trajectories of each suite family a rate estimator's training scores it on, tunes its SG on and fits its
    # oracle on; None: the suite's own.
    suite_trajectories: int | None

    def check(self) -> None:
        for key in ("warmup_pose_s", "warmup_rates_s", "max_lag_s"):
            check_number(f"eval.{key}", getattr(self, key), 0.0)
        check_integer("eval.figure_trajectory", self.figure_trajectory, 0)
        if self.suite_trajectories is not None:
            check_integer("eval.suite_trajectories", self.suite_trajectories, 1)

    def first_step(self, channel: int, dt: float) -> int:
        """Index of the first step after the warm-up of target channel `channel`."""
        pose = POSE.start <= channel < POSE.stop
        return math.ceil((self.warmup_pose_s if pose else self.warmup_rates_s) / dt - 1e-9)


def to_table_units(values: np.ndarray) -> np.ndarray:
    """Targets (..., 18) in SI -> the tables' units: every angular channel from rad to deg."""
    return np.where(ANGULAR_TARGETS, np.rad2deg(values), values)


def mse(truth: np.ndarray, prediction: np.ndarray) -> float:
    """Mean squared error over every element (eq. 4-1 over a group's channels)."""
    return float(np.mean((np.asarray(truth) - np.asarray(prediction)) ** 2))


def rmse(truth: np.ndarray, prediction: np.ndarray) -> float:
    """Root of :func:`mse`."""
    return math.sqrt(mse(truth, prediction))


def max_error(truth: np.ndarray, prediction: np.ndarray) -> float:
    """Largest absolute error over every element (eq. 4-2)."""
    return float(np.max(np.abs(np.asarray(truth) - np.asarray(prediction))))


def phase_delay(truth: np.ndarray, prediction: np.ndarray, dt: float, max_lag_s: float) -> float:
    """Delay in s of `prediction` behind `truth`, two 1-D signals (eq. 4-3 … 4-6).

    The lag τ (samples) within ±max_lag_s maximising |ρ(τ)|, the correlation of
    truth(t) with prediction(t + τ) normalised by both signals' norms, times dt.
    Positive: the prediction lags. NaN if either signal is constant.
    """
    y = np.asarray(truth, dtype=float) - np.mean(truth)
    y_hat = np.asarray(prediction, dtype=float) - np.mean(prediction)
    norm = np.linalg.norm(y) * np.linalg.norm(y_hat)
    if norm == 0.0:
        return math.nan
    n = len(y)
    lag = min(n - 1, math.floor(max_lag_s / dt + 1e-9))
    # only the lags searched: with `lag` zeros either side, valid-mode entry k is sum_t ŷ[t + k - lag] y[t]
    padded = np.pad(y_hat, lag)
    rho = np.correlate(padded, y, mode="valid") / norm  # index k is lag τ = k - lag
    return float((np.argmax(np.abs(rho)) - lag) * dt)


def grade(channel: str, metric: str, value: float) -> str:
    """Grade of Tables 5/6 for `metric` ('rmse' or 'max_error') of `channel` in table units; '' if none."""
    quantity = _QUANTITY.get(channel)
    if quantity is None or not math.isfinite(value):
        return ""
    bounds = _GRADE_BOUNDS[quantity][metric]
    return GRADES[sum(value >= b for b in bounds)]


def overall_grade(*grades: str) -> str:
    """The worst of several grades, as the paper's tables combine RMSE and Max Error."""
    graded = [g for g in grades if g]
    return max(graded, key=GRADES.index) if graded else ""


def accuracy_table(truth: np.ndarray, prediction: np.ndarray, dt: float, spec: EvalSpec) -> pd.DataFrame:
    """Per-channel accuracy of (N, T, 18) SI sequences, in table units (m, deg, …).

    Columns: rmse (all steps), rmse_after_warmup, max_error (after the warm-up),
    phase_delay_s (mean over trajectories, after the warm-up), the grades and
    the unit. A 'position' row pools x, y and z as the paper's Table 7 does.
    """
    y, y_hat = to_table_units(np.asarray(truth)), to_table_units(np.asarray(prediction))
    rows = {}
    for c, name in enumerate(TARGET_NAMES):
        start = spec.first_step(c, dt)
        after = (y[:, start:, c], y_hat[:, start:, c])
        delays = [phase_delay(a, b, dt, spec.max_lag_s) for a, b in zip(*after, strict=True)]
        finite = [d for d in delays if math.isfinite(d)]
        rows[name] = _row(name, (y[..., c], y_hat[..., c]), after, float(np.mean(finite)) if finite else math.nan)
    start = spec.first_step(POSE.start, dt)
    xyz = (y[..., POSITION], y_hat[..., POSITION])
    rows["position"] = _row("position", xyz, (xyz[0][:, start:], xyz[1][:, start:]), math.nan)
    table = pd.DataFrame.from_dict(rows, orient="index")
    table["unit"] = [*TABLE_UNITS, "m"]
    return table


def _row(name: str, whole: tuple[np.ndarray, np.ndarray], after: tuple[np.ndarray, np.ndarray], delay: float) -> dict:
    values = {
        "rmse": rmse(*whole),
        "rmse_after_warmup": rmse(*after),
        "max_error": max_error(*after),
        "phase_delay_s": delay,
    }
    values["grade_rmse"] = grade(name, "rmse", values["rmse"])
    values["grade_max_error"] = grade(name, "max_error", values["max_error"])
    values["grade"] = overall_grade(values["grade_rmse"], values["grade_max_error"])
    return values


def group_mse(truth: np.ndarray, prediction: np.ndarray) -> dict[str, float]:
    """Physical MSE (SI units) of each output group over all steps, as Table 4 reports it."""
    return {group: mse(truth[..., cols], prediction[..., cols]) for group, cols in TARGET_GROUPS.items()}


def flat_metrics(table: pd.DataFrame, mse_by_group: dict[str, float], prefix: str = "test") -> dict[str, float]:
    """MLflow metric names: <prefix>/rmse/<channel>, …/rmse_after_warmup/…, …/max_error/…,
    …/phase_delay_s/<channel> and <prefix>/mse/<group>."""
    metrics = {}
    for column in ("rmse", "rmse_after_warmup", "max_error", "phase_delay_s"):
        for channel, value in table[column].items():
            if math.isfinite(value):
                metrics[f"{prefix}/{column}/{channel}"] = float(value)
    metrics |= {f"{prefix}/mse/{group}": value for group, value in mse_by_group.items()}
    return metrics
