"""Metrics of §4.1 on hand-computed cases."""

import math
from dataclasses import replace

import numpy as np
import pytest

from stewart.core.metrics import (
    accuracy_table,
    flat_metrics,
    grade,
    group_mse,
    max_error,
    mse,
    overall_grade,
    phase_delay,
    rmse,
    to_table_units,
)


def test_mse_rmse_and_max_error_by_hand():
    truth, prediction = np.array([1.0, 2.0, 3.0, 4.0]), np.array([1.0, 1.0, 5.0, 4.0])
    assert mse(truth, prediction) == pytest.approx((0 + 1 + 4 + 0) / 4)
    assert rmse(truth, prediction) == pytest.approx(math.sqrt(1.25))
    assert max_error(truth, prediction) == 2.0


@pytest.mark.parametrize("shift", [-7, -1, 0, 3, 12])
def test_a_known_shift_of_k_samples_comes_back_as_k_dt(shift):
    dt, n, pad = 0.02, 1000, 50
    t = np.arange(-pad, n + pad) * dt
    signal = np.sin(2 * np.pi * 0.05 * t) + 0.5 * np.sin(2 * np.pi * 1.3 * t + 1.0)
    truth = signal[pad : pad + n]
    prediction = signal[pad - shift : pad - shift + n]  # prediction(t) = truth(t - shift): it lags by shift samples
    assert phase_delay(truth, prediction, dt, max_lag_s=1.0) == pytest.approx(shift * dt)


def test_phase_delay_picks_the_strongest_anticorrelation_too():
    t = np.arange(-10, 510) * 0.02
    signal = np.sin(2 * np.pi * 1.1 * t)
    truth, prediction = signal[10:510], -signal[8:508]
    assert phase_delay(truth, prediction, 0.02, max_lag_s=0.3) == pytest.approx(0.04)


def test_phase_delay_of_a_constant_signal_is_nan():
    assert math.isnan(phase_delay(np.ones(100), np.linspace(0, 1, 100), 0.02, 1.0))


@pytest.mark.parametrize(
    ("channel", "metric", "value", "expected"),
    [
        ("x", "rmse", 0.00302, "excellent"),  # Table 7's position row
        ("position", "max_error", 0.0060, "excellent"),
        ("pitch", "max_error", 0.164, "good"),
        ("yaw", "max_error", 0.615, "fair"),
        ("az", "rmse", 0.01362, "fair"),
        ("vx", "rmse", 0.004, "good"),  # a bound belongs to the grade above it
        ("vx", "max_error", 0.05, "poor"),
        ("roll_rate", "rmse", 0.1, ""),  # no thresholds for angular rates
    ],
)
def test_grades_follow_tables_5_and_6(channel, metric, value, expected):
    assert grade(channel, metric, value) == expected


def test_overall_grade_is_the_worse_of_rmse_and_max_error():
    assert overall_grade("good", "fair") == "fair"
    assert overall_grade("excellent", "") == "excellent"


def test_table_units_turn_radians_to_degrees_only_for_angles():
    values = np.full(18, np.pi)
    converted = to_table_units(values)
    angular = [3, 4, 5, 9, 10, 11, 15, 16, 17]
    np.testing.assert_allclose(converted[angular], 180.0)
    np.testing.assert_array_equal(np.delete(converted, angular), np.pi)


def test_accuracy_table_leaves_the_warmup_out_of_max_error(protocol):
    dt, n_steps = 0.02, 200
    truth = np.zeros((2, n_steps, 18))
    prediction = truth.copy()
    prediction[:, :12, :6] = 1.0  # a start-up transient inside the 0.25 s pose window (12.5 steps)
    prediction[:, :25, 6:] = 1.0  # and inside the 0.5 s window of the rates
    prediction[:, 100, 0] = 0.01  # one real error after it
    table = accuracy_table(truth, prediction, dt, protocol)
    assert table.loc["x", "max_error"] == pytest.approx(0.01)
    assert table.loc["y", "max_error"] == 0.0
    assert table.loc["vx", "max_error"] == 0.0
    assert table.loc["x", "rmse"] > table.loc["x", "rmse_after_warmup"] > 0
    assert table.loc["roll", "unit"] == "deg"
    assert table.loc["roll", "rmse"] == pytest.approx(np.rad2deg(1.0) * math.sqrt(12 / 200))
    assert table.loc["position", "max_error"] == pytest.approx(0.01)


def test_flat_metric_names_and_group_mse_in_si(protocol):
    truth = np.broadcast_to(np.sin(np.arange(50) * 0.3)[None, :, None], (1, 50, 18))
    prediction = truth + np.repeat([0.1, 0.2, 0.3], 6)
    table = accuracy_table(truth, prediction, 0.02, protocol)
    metrics = flat_metrics(table, group_mse(truth, prediction))
    assert metrics["test/mse/pose"] == pytest.approx(0.01)
    assert metrics["test/mse/velocity"] == pytest.approx(0.04)
    assert metrics["test/mse/acceleration"] == pytest.approx(0.09)
    assert metrics["test/rmse/x"] == pytest.approx(0.1)
    assert metrics["test/rmse/roll"] == pytest.approx(np.rad2deg(0.1))
    assert {"test/max_error/vx", "test/rmse_after_warmup/az", "test/phase_delay_s/yaw"} <= metrics.keys()


@pytest.mark.parametrize(
    ("key", "value"), [("warmup_pose_s", -0.1), ("max_lag_s", float("nan")), ("figure_trajectory", 1.5)]
)
def test_bad_eval_values_name_the_key(protocol, key, value):
    with pytest.raises(ValueError, match=f"eval.{key}"):
        replace(protocol, **{key: value})
