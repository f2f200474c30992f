"""Sensor models (``conf/sensor/``): what a real platform measures of its legs, applied after the exact kinematics.

- ``ideal``: the exact lengths, rates and accelerations, the paper's inputs;
- ``gaussian``: all three with additive Gaussian noise, a σ each;
- ``encoder``: only the lengths, quantized to the encoder's resolution after Gaussian jitter; the
  rates and accelerations come from a causal estimator on the measured lengths (backward
  differences, or a causal Savitzky-Golay fit of the last `window` samples).

Lengths are in m throughout; sensor parameters are in µm (µm/s, µm/s²), as encoders are specified.
Every estimator is causal: the estimate at step k uses samples 0 … k only.
"""

from __future__ import annotations

import functools
import math
from abc import ABC, abstractmethod
from collections.abc import Sequence
from dataclasses import dataclass
from typing import ClassVar

import numpy as np

from stewart.core import channels
from stewart.core.channels import Motion
from stewart.core.spec import Polymorphic, check_choice, check_integer, check_number

MICRON = 1e-6  # m
# µm: the encoder the rate estimator's headline figures are at (its report's estimator, the realtime table's,
# the learning curve's and the window study's), and the one a run with no encoder is scored through
HEADLINE_RESOLUTION_UM = 10.0


RATE_ESTIMATORS = ("backward", "savgol")


@dataclass
class SensorSpec(Polymorphic, ABC):
    """A sensor model (`sensor` config group, conf/sensor/): `name` picks the model."""

    group: ClassVar[str] = "sensor"
    registry: ClassVar[dict[str, type[Polymorphic]]] = {}

    name: str

    exact: ClassVar[bool] = False  # whether the model reads the legs unchanged

    def check_steps(self, n_steps: int) -> None:
        """Raise ValueError naming the key if the model cannot read sequences of `n_steps` samples."""

    @abstractmethod
    def measure(self, legs: Motion, dt: float, rng: np.random.Generator) -> Motion:
        """The measured (or estimated) lengths, rates and accelerations of exact `legs` sampled every `dt` s."""


@dataclass
class IdealSpec(SensorSpec):
    """The exact legs (conf/sensor/ideal.yaml)."""

    kind: ClassVar[str] = "ideal"
    exact: ClassVar[bool] = True

    def measure(self, legs: Motion, dt: float, rng: np.random.Generator) -> Motion:
        return legs


@dataclass
class GaussianSpec(SensorSpec):
    """Additive white Gaussian noise on each of L, L' and L'' (conf/sensor/gaussian.yaml), σ in µm, µm/s, µm/s²."""

    kind: ClassVar[str] = "gaussian"

    length_sigma_um: float
    rate_sigma_um_s: float
    accel_sigma_um_s2: float

    def check(self) -> None:
        super().check()
        for key in ("length_sigma_um", "rate_sigma_um_s", "accel_sigma_um_s2"):
            check_number(f"sensor.{key}", getattr(self, key), 0.0)

    def measure(self, legs: Motion, dt: float, rng: np.random.Generator) -> Motion:
        sigmas = (self.length_sigma_um, self.rate_sigma_um_s, self.accel_sigma_um_s2)
        return tuple(x + rng.normal(0.0, s * MICRON, x.shape) for x, s in zip(legs, sigmas, strict=True))  # type: ignore[return-value]


@dataclass
class EncoderSpec(SensorSpec):
    """A length encoder (conf/sensor/encoder.yaml): counts of `resolution_um` after Gaussian jitter of
    `noise_um`; rates and accelerations from the causal estimator `rates` ("backward" differences, or
    "savgol": a polynomial of `order` fitted to the last `window` samples, evaluated at the newest)."""

    kind: ClassVar[str] = "encoder"

    resolution_um: float
    noise_um: float
    rates: str
    window: int
    order: int

    def check(self) -> None:
        super().check()
        check_number("sensor.resolution_um", self.resolution_um, 0.0, strict=True)
        check_number("sensor.noise_um", self.noise_um, 0.0)
        check_estimator("sensor.", self.rates, self.window, self.order)

    def check_steps(self, n_steps: int) -> None:
        if self.rates == "savgol" and self.window > n_steps:
            raise ValueError(f"sensor.window ({self.window}) is longer than the data ({n_steps} steps)")

    def measure(self, legs: Motion, dt: float, rng: np.random.Generator) -> Motion:
        lengths = legs[0]
        self.check_steps(lengths.shape[-2])
        step = self.resolution_um * MICRON
        measured = np.round((lengths + rng.normal(0.0, self.noise_um * MICRON, lengths.shape)) / step) * step
        return measured, *self.rates_of(measured, dt)

    def rates_of(self, lengths: np.ndarray, dt: float) -> tuple[np.ndarray, np.ndarray]:
        """The causal estimates of L' and L'' (…, T, 6) from measured lengths (…, T, 6) sampled every `dt` s:
        what a model trained with this sensor reads beside the lengths."""
        return estimate_rates(lengths, dt, self.rates, self.window, self.order)


def check_estimator(prefix: str, rates: str, window: int, order: int) -> None:
    """ValueError naming the config key (`prefix` + ``rates``, ``window``, ``order``) of a bad estimator setting."""
    check_choice(f"{prefix}rates", rates, RATE_ESTIMATORS)
    check_integer(f"{prefix}window", window, 3)
    check_integer(f"{prefix}order", order, 2)
    if order >= window:
        raise ValueError(f"{prefix}order ({order}) must be below {prefix}window ({window})")


def estimate_rates(
    lengths: np.ndarray, dt: float, rates: str, window: int, order: int
) -> tuple[np.ndarray, np.ndarray]:
    """Causal L' and L'' (…, T, 6) of lengths (…, T, 6) sampled every `dt` s: `rates` "backward" differences, or
    "savgol" (degree `order` over the last `window` samples)."""
    if rates == "backward":
        return backward_differences(lengths, dt)
    return causal_savgol(lengths, dt, window, order)


def read(sensor: SensorSpec, inputs: np.ndarray, dt: float, streams: Sequence[np.random.SeedSequence]) -> np.ndarray:
    """Exact leg channels (n, T, 18) as `sensor` measures them, trajectory i's noise drawn from `streams[i]`,
    so a trajectory reads the same whichever batch it is in; (n, T, 18)."""
    out = np.empty_like(inputs)
    for row, stream in enumerate(streams):
        out[row] = channels.join(*sensor.measure(channels.split(inputs[row]), dt, np.random.default_rng(stream)))
    return out


def backward_differences(lengths: np.ndarray, dt: float) -> tuple[np.ndarray, np.ndarray]:
    """Causal first and second backward differences along time, (…, T, 6) each; 0 until there is history."""
    rate, accel = np.zeros_like(lengths), np.zeros_like(lengths)
    rate[..., 1:, :] = np.diff(lengths, axis=-2) / dt
    accel[..., 2:, :] = np.diff(lengths, n=2, axis=-2) / dt**2
    return rate, accel


def causal_savgol(
    lengths: np.ndarray, dt: float, window: int, order: int, taper: float = 0.0
) -> tuple[np.ndarray, np.ndarray]:
    """Rate and acceleration at each step from a degree-`order` least-squares polynomial through the last
    `window` samples (fewer at the start, down to order + 1), evaluated at the newest: causal, (…, T, 6). With
    `taper` the full window's fit weighs its samples as :func:`savgol_weights` says; the start-up's, over fewer
    samples, does not."""
    steps = lengths.shape[-2]
    rate, accel = np.zeros_like(lengths), np.zeros_like(lengths)
    head = min(window - 1, steps)  # the start-up: every sample so far
    if head > order:
        span = lengths[..., :head, :]
        rate[..., order:head, :] = np.einsum("kt,...tj->...kj", _startup(head, order, 1, dt), span)
        accel[..., order:head, :] = np.einsum("kt,...tj->...kj", _startup(head, order, 2, dt), span)
    if steps >= window:
        windows = np.lib.stride_tricks.sliding_window_view(lengths, window, axis=-2)  # (…, T - W + 1, 6, W)
        rate[..., window - 1 :, :] = windows @ savgol_weights(window, order, 1, dt, taper)
        accel[..., window - 1 :, :] = windows @ savgol_weights(window, order, 2, dt, taper)
    return rate, accel


@functools.cache
def _startup(head: int, order: int, deriv: int, dt: float) -> np.ndarray:
    """The start-up's weights (head - order, head): row k - order the degree-`order` fit's derivative `deriv` at
    sample k over samples 0 … k (zeros after)."""
    table = np.zeros((head - order, head))
    for k in range(order, head):
        table[k - order, : k + 1] = savgol_weights(k + 1, order, deriv, dt)
    table.flags.writeable = False
    return table


@functools.cache
def savgol_weights(width: int, order: int, deriv: int, dt: float, taper: float = 0.0) -> np.ndarray:
    """Savitzky-Golay weights (width,) of derivative `deriv` at the newest of `width` samples, oldest first, units
    1/s^deriv: the least-squares polynomial of degree `order` through the samples, differentiated at the newest
    (cached: filters are tuned over many windows, each with its start-up fits).

    With `taper` β > 0 the fit is weighted: sample i of the window (0 the oldest) by ((i + ½) / width)^β, the
    Jacobi weight (1 + x)^β of x ∈ [-1, 1] at each sample's midpoint (up to a constant). That is the discrete,
    delay-free algebraic differentiator of Mboup, Join & Fliess (Numer. Algorithms 50, 2009) with α = 0: the
    window's old end counts less, the newest samples fully.

    scipy.signal.savgol_coeffs(width, order, deriv, dt, pos=width - 1, use="dot") gives the untapered weights
    (tests/core/test_sensors.py holds one to the other, and the tapered to numpy's weighted polyfit), but
    importing scipy.signal costs a command over a second, and ``stewart-fk``'s default path fits these."""
    if deriv > order:
        coeffs = np.zeros(width)
    else:
        # time in windows before the newest, oldest first: in [-1, 0], so a high order's powers stay well conditioned
        samples = np.arange(1 - width, 1, dtype=np.float64) / width
        root = np.sqrt(((np.arange(width) + 0.5) / width) ** taper)  # least squares weighs each residual by its root
        fit = np.linalg.pinv(root[:, None] * samples[:, None] ** np.arange(order + 1)) * root  # samples -> coefficients
        coeffs = fit[deriv] * math.factorial(deriv) / (dt * width) ** deriv
    coeffs.flags.writeable = False
    return coeffs


SENSORS = SensorSpec.registry  # name -> sensor model class: ideal, gaussian, encoder
