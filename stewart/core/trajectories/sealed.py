"""The sealed suite's motion kinds (conf/suite/sealed.yaml): motion that no training family and no design suite
has, for scoring the rate estimator on what it never saw and what its design never looked at. No preset, sweep
or design choice reads them (tests/core/test_trajectories_sealed.py holds that no config but the sealed suite
names them), and they have no option in conf/trajectory/.

- ``hops``: one sinusoid a DOF whose frequency hops to a new one every few seconds, through a smooth ramp, its
  phase continuous;
- ``plateau``: a saturated sinusoid, A tanh(β sin(2π f t + φ)) / tanh β: flat tops, quick transitions;
- ``drift``: a constant-velocity drift across the trajectory with a small fast vibration on it;
- ``cruise``: moves between random poses that cruise at constant speed between smooth accelerations, with dwells.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import ClassVar

import numpy as np

from stewart.core.channels import Motion
from stewart.core.sampling import Parameters
from stewart.core.spec import check_number
from stewart.core.trajectories.base import SampledSpec, check_ranges
from stewart.core.trajectories.moves import PointToPointSpec


def _uniform(unit: np.ndarray, bounds: tuple[float, float]) -> np.ndarray:
    return bounds[0] + (bounds[1] - bounds[0]) * unit


def _amplitudes(unit: np.ndarray, position: float, attitude_deg: float) -> np.ndarray:
    """Uniform draws (…, 6) onto amplitudes in [0, position] m and [0, attitude_deg] deg (in rad)."""
    return unit * np.array([position] * 3 + [math.radians(attitude_deg)] * 3)


def smoothstep(tau: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The quintic smoothstep S(τ) = 10τ³ − 15τ⁴ + 6τ⁵ on τ clipped to [0, 1], its integral from 0 and its
    derivative: (∫S, S, S')."""
    tau = np.clip(tau, 0.0, 1.0)
    return 2.5 * tau**4 - 3 * tau**5 + tau**6, tau**3 * (10 - 15 * tau + 6 * tau**2), 30 * tau**2 * (1 - tau) ** 2


@dataclass
class SwingFamily(SampledSpec):
    """A family of one swing a DOF, its amplitude uniform to `position_amplitude` (m) and
    `attitude_amplitude_deg` (deg)."""

    position_amplitude: float
    attitude_amplitude_deg: float

    def check(self) -> None:
        super().check()
        check_number("trajectory.position_amplitude", self.position_amplitude, 0.0)
        check_number("trajectory.attitude_amplitude_deg", self.attitude_amplitude_deg, 0.0)

    def amplitudes(self, unit: np.ndarray) -> np.ndarray:
        """Uniform draws (…, 6) onto the DOFs' amplitudes (m, rad)."""
        return _amplitudes(unit, self.position_amplitude, self.attitude_amplitude_deg)


@dataclass
class HopsSpec(SwingFamily):
    """One sinusoid a DOF whose frequency, uniform in `frequency_hz`, hops to a new draw every `hold_s` s
    (uniform), through a quintic ramp of `ramp_s` s; amplitudes uniform to `position_amplitude` (m) and
    `attitude_amplitude_deg` (deg), phases uniform."""

    kind: ClassVar[str] = "hops"

    frequency_hz: tuple[float, float]
    hold_s: tuple[float, float]
    ramp_s: float

    def check(self) -> None:
        super().check()
        check_ranges(self, ("frequency_hz", "hold_s"), 0.0)
        check_number("trajectory.ramp_s", self.ramp_s, 0.0, strict=True)
        if self.hold_s[0] < self.ramp_s:
            raise ValueError(f"trajectory.hold_s must be at least ramp_s, {self.ramp_s}, got {self.hold_s}")

    def _hops(self, duration: float) -> int:
        return math.ceil(duration / self.hold_s[0]) + 1

    def unit_shape(self, duration: float) -> tuple[int, ...]:
        hops = self._hops(duration)
        return (6 + 6 + 6 * (hops + 1) + hops,)

    def scale(self, unit: np.ndarray, duration: float) -> Parameters:
        hops = self._hops(duration)
        frequency = unit[..., 12 : 12 + 6 * (hops + 1)].reshape(*unit.shape[:-1], hops + 1, 6)
        return Parameters(
            {
                "amplitude": self.amplitudes(unit[..., :6]),
                "phase": 2 * math.pi * unit[..., 6:12],
                "frequency": _uniform(frequency, self.frequency_hz),
                "hop": np.cumsum(_uniform(unit[..., 12 + 6 * (hops + 1) :], self.hold_s), axis=-1),
            }
        )

    def motion(self, home: np.ndarray, params: Parameters, t: np.ndarray) -> Motion:
        frequency, hop = params["frequency"], params["hop"]  # (n, H + 1, 6), (n, H)
        jump = np.diff(frequency, axis=1)[:, None]  # (n, 1, H, 6)
        since = t[None, :, None] - hop[:, None, :]  # (n, T, H)
        area, level, slope = smoothstep(since / self.ramp_s)
        ramped = np.where(since > self.ramp_s, since - self.ramp_s / 2, self.ramp_s * area)  # ∫ of each ramp
        start = frequency[:, :1]  # (n, 1, 6)
        cycles = start * t[None, :, None] + (jump * ramped[..., None]).sum(axis=2)  # ∫ f dt, (n, T, 6)
        rate_hz = start + (jump * level[..., None]).sum(axis=2)
        slope_hz = (jump * slope[..., None]).sum(axis=2) / self.ramp_s
        angle = params["phase"][:, None] + 2 * math.pi * cycles
        amplitude = params["amplitude"][:, None]
        omega, omega_dot = 2 * math.pi * rate_hz, 2 * math.pi * slope_hz
        pose = home + amplitude * np.sin(angle)
        rate = amplitude * omega * np.cos(angle)
        accel = amplitude * (omega_dot * np.cos(angle) - omega**2 * np.sin(angle))
        return pose, rate, accel


@dataclass
class PlateauSpec(SwingFamily):
    """A saturated sinusoid a DOF, A tanh(β sin(2π f t + φ)) / tanh β: frequency uniform in `frequency_hz`,
    sharpness β uniform in `sharpness`, amplitudes uniform to `position_amplitude` (m) and
    `attitude_amplitude_deg` (deg), phases uniform."""

    kind: ClassVar[str] = "plateau"

    frequency_hz: tuple[float, float]
    sharpness: tuple[float, float]

    def check(self) -> None:
        super().check()
        check_ranges(self, ("frequency_hz",), 0.0)
        check_ranges(self, ("sharpness",))
        if self.sharpness[0] <= 0:
            raise ValueError(f"trajectory.sharpness must be positive, got {self.sharpness}")

    def unit_shape(self, duration: float) -> tuple[int, ...]:
        return (4, 6)

    def scale(self, unit: np.ndarray, duration: float) -> Parameters:
        return Parameters(
            {
                "amplitude": self.amplitudes(unit[..., 0, :]),
                "omega": 2 * math.pi * _uniform(unit[..., 1, :], self.frequency_hz),
                "phase": 2 * math.pi * unit[..., 2, :],
                "sharpness": _uniform(unit[..., 3, :], self.sharpness),
            }
        )

    def motion(self, home: np.ndarray, params: Parameters, t: np.ndarray) -> Motion:
        amplitude, omega, beta = (params[k][:, None] for k in ("amplitude", "omega", "sharpness"))
        angle = omega * t[None, :, None] + params["phase"][:, None]
        u = beta * np.sin(angle)
        du, ddu = beta * omega * np.cos(angle), -beta * omega**2 * np.sin(angle)
        level, sech2 = np.tanh(u), 1.0 / np.cosh(u) ** 2
        scale = amplitude / np.tanh(beta)
        return home + scale * level, scale * sech2 * du, scale * sech2 * (ddu - 2 * level * du**2)


@dataclass
class DriftSpec(SampledSpec):
    """A constant-velocity drift a DOF from -D to +D over the trajectory (D uniform to `drift_position` m and
    `drift_attitude_deg` deg, its sign random) with a vibration on it: a sinusoid of frequency uniform in
    `vibration_hz` and amplitude uniform to `vibration_position` (m) and `vibration_attitude_deg` (deg)."""

    kind: ClassVar[str] = "drift"

    drift_position: float
    drift_attitude_deg: float
    vibration_position: float
    vibration_attitude_deg: float
    vibration_hz: tuple[float, float]

    def check(self) -> None:
        super().check()
        for key in ("drift_position", "drift_attitude_deg", "vibration_position", "vibration_attitude_deg"):
            check_number(f"trajectory.{key}", getattr(self, key), 0.0)
        check_ranges(self, ("vibration_hz",), 0.0)

    def unit_shape(self, duration: float) -> tuple[int, ...]:
        return (4, 6)

    def scale(self, unit: np.ndarray, duration: float) -> Parameters:
        drift = (2 * unit[..., 0, :] - 1) * np.array(
            [self.drift_position] * 3 + [math.radians(self.drift_attitude_deg)] * 3
        )
        return Parameters(
            {
                "drift": drift,
                "duration": np.full(unit.shape[:-2], duration),
                "amplitude": _amplitudes(unit[..., 1, :], self.vibration_position, self.vibration_attitude_deg),
                "omega": 2 * math.pi * _uniform(unit[..., 2, :], self.vibration_hz),
                "phase": 2 * math.pi * unit[..., 3, :],
            }
        )

    def motion(self, home: np.ndarray, params: Parameters, t: np.ndarray) -> Motion:
        drift, duration = params["drift"][:, None], params["duration"][:, None, None]
        amplitude, omega = params["amplitude"][:, None], params["omega"][:, None]
        angle = omega * t[None, :, None] + params["phase"][:, None]
        velocity = 2 * drift / duration
        pose = home + drift * (2 * t[None, :, None] / duration - 1) + amplitude * np.sin(angle)
        return pose, velocity + amplitude * omega * np.cos(angle), -amplitude * omega**2 * np.sin(angle)


@dataclass
class CruiseSpec(PointToPointSpec):
    """:class:`PointToPointSpec`'s moves and dwells, each move cruising at constant speed between a smooth
    acceleration and deceleration, each `blend` (uniform, a fraction of the move) long."""

    kind: ClassVar[str] = "cruise"

    blend: tuple[float, float]

    def check(self) -> None:
        super().check()
        check_ranges(self, ("blend",), 0.0)
        if not self.blend[0] > 0 and self.blend[1] < 0.5:
            raise ValueError(f"trajectory.blend must be fractions in (0, 0.5), got {self.blend}")

    def unit_shape(self, duration: float) -> tuple[int, ...]:
        return (super().unit_shape(duration)[0] + self._moves(duration),)

    def scale(self, unit: np.ndarray, duration: float) -> Parameters:
        moves = self._moves(duration)
        params = super().scale(unit[..., :-moves], duration)
        return Parameters(params.arrays | {"blend": _uniform(unit[..., -moves:], self.blend)})

    def profile(self, tau: np.ndarray, params: Parameters, move: np.ndarray) -> tuple[np.ndarray, ...]:
        """The move's fraction done (s), and its first and second derivatives in τ: a smoothstep speed up over
        the blend c, a cruise at 1 / (1 − c), the mirror down."""
        c = np.take_along_axis(params["blend"], np.minimum(move, params["blend"].shape[1] - 1), axis=1)[..., None]
        top = 1.0 / (1.0 - c)
        head = np.minimum(tau, 1.0 - tau)  # the nearer end, mirrored
        u = np.clip(head / c, 0.0, 1.0)
        ramp_s = top * c * (u**3 - u**4 / 2)
        ramp_ds, ramp_dds = top * (3 * u**2 - 2 * u**3), top * 6 * u * (1 - u) / c
        cruise = head > c
        near = np.where(cruise, top * (c / 2 + head - c), ramp_s)
        ds = np.where(cruise, top, ramp_ds)
        dds = np.where(cruise, 0.0, ramp_dds)
        rising = tau <= 0.5
        return np.where(rising, near, 1.0 - near), ds, np.where(rising, dds, -dds)
