"""Sensor models: noise statistics, encoder quantization, causal and exact rate estimators, bad parameters."""

from dataclasses import replace

import numpy as np
import pytest

from stewart.config.compose import compose
from stewart.config.schemas import EvaluateSpec
from stewart.core.sensors import MICRON, SensorSpec, backward_differences, causal_savgol, savgol_weights

DT = 0.02


def sensor(option: str, *overrides: str) -> SensorSpec:
    extra = [o.replace("sensor.", "suite.sensors.probe.") for o in overrides]
    cfg = compose(["run=r", "suite=generalization", f"+sensor@suite.sensors.probe={option}", *extra], "evaluate")
    return EvaluateSpec.from_config(cfg).suite.sensors["probe"]


def legs(n: int = 4, steps: int = 400) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Smooth leg motions about 2.1 m and their exact rates, (n, steps, 6) each."""
    t = np.arange(steps)[None, :, None] * DT
    omega = np.linspace(0.2, 1.2, 6)[None, None, :] * (1 + np.arange(n))[:, None, None] / n
    return 2.1 + 0.05 * np.sin(omega * t), 0.05 * omega * np.cos(omega * t), -0.05 * omega**2 * np.sin(omega * t)


def test_the_ideal_sensor_passes_the_exact_legs():
    exact = legs()
    assert all(a is b for a, b in zip(sensor("ideal").measure(exact, DT, np.random.default_rng(0)), exact, strict=True))


def test_gaussian_noise_has_the_configured_sigmas():
    exact = legs(50, 1000)
    measured = sensor("gaussian").measure(exact, DT, np.random.default_rng(1))
    for got, want, sigma_um in zip(measured, exact, (5.0, 250.0, 12500.0), strict=True):
        assert np.std(got - want) / MICRON == pytest.approx(sigma_um, rel=0.01)
        assert abs(np.mean(got - want)) / MICRON < 0.01 * sigma_um


@pytest.mark.parametrize("resolution", [1.0, 10.0, 100.0])
def test_an_encoder_reads_whole_counts_of_its_resolution(resolution):
    exact = legs()
    lengths, _, _ = sensor("encoder", f"sensor.resolution_um={resolution}", "sensor.noise_um=0").measure(
        exact, DT, np.random.default_rng(2)
    )
    counts = lengths / (resolution * MICRON)
    np.testing.assert_allclose(counts, np.round(counts), atol=1e-6)
    steps = np.abs(np.diff(np.round(counts), axis=1))
    assert steps.max() >= 1
    assert set(np.unique(steps)) <= set(range(int(steps.max()) + 1))
    assert np.abs(lengths - exact[0]).max() <= resolution * MICRON / 2 * (1 + 1e-9)  # rounding, no noise


@pytest.mark.parametrize("estimator", ["backward", "savgol"])
def test_a_rate_estimate_never_depends_on_a_later_sample(estimator):
    exact = legs(2, 200)[0]
    rates = (
        (lambda x: backward_differences(x, DT)) if estimator == "backward" else (lambda x: causal_savgol(x, DT, 15, 2))
    )
    before = rates(exact)
    changed = exact.copy()
    changed[:, 120:] += 1e-3  # change the future from step 120 on
    after = rates(changed)
    for a, b in zip(before, after, strict=True):
        np.testing.assert_array_equal(a[:, :120], b[:, :120])
        assert not np.array_equal(a[:, 120:], b[:, 120:])


def test_causal_savitzky_golay_of_order_2_is_exact_on_a_parabola():
    t = np.arange(100)[None, :, None] * DT
    lengths = np.broadcast_to(2.0 + 0.3 * t - 0.7 * t**2, (1, 100, 6))
    rate, accel = causal_savgol(lengths, DT, 15, 2)
    np.testing.assert_allclose(rate[:, 2:], np.broadcast_to(0.3 - 1.4 * t, (1, 100, 6))[:, 2:], atol=1e-9)
    np.testing.assert_allclose(accel[:, 2:], -1.4, atol=1e-7)


def test_the_encoder_estimates_rates_far_better_with_savitzky_golay_than_with_differences():
    exact = legs(8, 600)
    rng = np.random.default_rng(3)
    backward = sensor("encoder", "sensor.rates=backward").measure(exact, DT, rng)
    savgol = sensor("encoder", "sensor.rates=savgol", "sensor.window=15").measure(exact, DT, np.random.default_rng(3))

    def error(m):
        return np.sqrt(np.mean((m[2][:, 50:] - exact[2][:, 50:]) ** 2))

    assert error(savgol) < error(backward) / 5


@pytest.mark.parametrize(
    ("option", "override", "key"),
    [
        ("gaussian", "sensor.length_sigma_um=-1", "sensor.length_sigma_um"),
        ("encoder", "sensor.resolution_um=0", "sensor.resolution_um"),
        ("encoder", "sensor.noise_um=-0.5", "sensor.noise_um"),
        ("encoder", "sensor.rates=kalman", "sensor.rates"),
        ("encoder", "sensor.order=25", "sensor.order"),
    ],
)
def test_impossible_sensor_parameters_name_the_key(option, override, key):
    with pytest.raises(ValueError, match=key.replace(".", r"\.")):
        sensor(option, override)


def test_a_filter_window_longer_than_the_data_names_the_key():
    encoder = replace(sensor("encoder"), window=500)
    with pytest.raises(ValueError, match=r"sensor\.window \(500\) is longer than the data \(400 steps\)"):
        encoder.measure(legs(), DT, np.random.default_rng(0))


@pytest.mark.parametrize(("width", "order", "deriv"), [(5, 2, 1), (9, 3, 2), (51, 3, 1), (201, 2, 2), (7, 2, 3)])
def test_the_savitzky_golay_weights_are_scipys(width, order, deriv):
    from scipy.signal import savgol_coeffs

    expected = savgol_coeffs(width, order, deriv, DT, pos=width - 1, use="dot")
    np.testing.assert_allclose(savgol_weights(width, order, deriv, DT), expected, rtol=1e-8, atol=1e-8 / DT**deriv)


@pytest.mark.parametrize(("width", "order", "deriv", "taper"), [(11, 2, 1, 1.0), (51, 5, 2, 2.0), (251, 6, 1, 8.0)])
def test_tapered_weights_are_numpys_weighted_polyfit_at_the_newest(width, order, deriv, taper):
    samples = np.random.default_rng(width).normal(size=width)
    t = np.arange(1 - width, 1) * DT  # s, the newest at 0
    weight = ((np.arange(width) + 0.5) / width) ** taper  # the oldest least
    fit = np.polynomial.Polynomial.fit(t, samples, order, w=np.sqrt(weight), domain=[t[0], 0.0])
    expected = fit.deriv(deriv)(0.0)
    got = savgol_weights(width, order, deriv, DT, taper) @ samples
    np.testing.assert_allclose(got, expected, rtol=1e-7)


def test_a_tapered_fit_is_exact_on_polynomials_of_its_order_and_weighs_the_old_end_less():
    t = np.arange(-100, 1) * DT
    cubic = 0.3 - 0.2 * t + 0.5 * t**2 - 0.7 * t**3
    tapered, plain = savgol_weights(101, 3, 2, DT, 3.0), savgol_weights(101, 3, 2, DT)
    assert tapered @ cubic == pytest.approx(2 * 0.5, rel=1e-9)  # d²/dt² at t = 0
    assert np.abs(tapered[:10]).sum() < 0.2 * np.abs(plain[:10]).sum()
