"""Reading a run's logged suite scores: the report's quantities, pooled over their channels, and which estimator
each column of a table is."""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence

import numpy as np
import pandas as pd

from stewart.data.suite import SuiteSpec
from stewart.training.evaluate import metric_name

# The generalization report: the learned models of these presets on every family of a suite.
GENERALIZATION_PRESETS = {"paper": "paper LSTM", "best": "best MLP", "mixture": "mixture MLP"}


# Models trained through the encoder sensor model: in the report when the store has them scored.
SENSOR_PRESETS = {
    "encoder_mlp": "encoder MLP",
    "encoder_lstm": "encoder LSTM",
    "encoder_lstm_lengths": "encoder LSTM on lengths",
}


LABELS = GENERALIZATION_PRESETS | SENSOR_PRESETS


# The report's four quantities, pooled over their channels (as Table 7 pools x, y and z), in table units.
QUANTITIES = {
    "position": ("position", "m"),
    "attitude": (("roll", "pitch", "yaw"), "deg"),
    "velocity": (("vx", "vy", "vz"), "m/s"),
    "acceleration": (("ax", "ay", "az"), "m/s²"),
}


def suite_score(
    run: pd.Series, estimator: str, family: str, channel: str, sensor: str = "ideal", metric: str = "rmse"
) -> float:
    """One logged suite score of `run`, RMSE over all steps by default (NaN if it has none)."""
    return float(run.get(f"metrics.{metric_name(estimator, family, sensor, metric, channel)}", math.nan))


def pooled_rmse(score: Callable[[str], float], quantity: str) -> float:
    """RMSE of a quantity over its channels from each channel's RMSE `score`: the root of their mean square
    (equal sample counts)."""
    names, _ = QUANTITIES[quantity]
    if isinstance(names, str):
        return score(names)
    return math.sqrt(np.mean([score(c) ** 2 for c in names]))


def pooled(
    run: pd.Series, estimator: str, family: str, quantity: str, sensor: str = "ideal", metric: str = "rmse"
) -> float:
    """A suite score of a quantity, pooled over its channels (:func:`pooled_rmse`)."""
    return pooled_rmse(lambda c: suite_score(run, estimator, family, c, sensor, metric), quantity)


def estimator_columns(runs: dict[str, pd.Series], hybrids: Sequence[str] = ()) -> dict[str, tuple[pd.Series, str]]:
    """Column label -> (run, estimator): each learned model, then NR, NR + filter, and the hybrid of each of the
    presets `hybrids` (default: of the last model)."""
    columns = {LABELS.get(preset, preset): (run, "model") for preset, run in runs.items()}
    last = list(runs.values())[-1]
    columns["Newton-Raphson"] = (last, "newton_raphson")
    columns["NR + filter"] = (last, "newton_raphson_filter")
    for preset in hybrids or list(runs)[-1:]:
        columns[f"hybrid ({LABELS.get(preset, preset)} + NR)"] = (runs[preset], "hybrid")
    return columns


def sensor_columns(runs: dict[str, pd.Series]) -> dict[str, tuple[pd.Series, str]]:
    """The sensor section's estimators: every model, NR, NR + filter, and the hybrid of each sensor-trained model
    (of the last model when there is none)."""
    return estimator_columns(runs, [p for p in runs if p in SENSOR_PRESETS])


def encoder_sensors(suite: SuiteSpec) -> list[tuple[str, float]]:
    """The suite's encoder sensor models as (key, resolution µm), finest first."""
    found = [(key, s.resolution_um) for key, s in suite.sensors.items() if hasattr(s, "resolution_um")]
    return sorted(found, key=lambda entry: entry[1])
