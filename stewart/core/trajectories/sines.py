"""The families whose DOFs are sums of sinusoids: ``sine`` (and ``multisine``), ``continuum``, ``smooth_random``,
and ``chirp``, one sinusoid a DOF whose frequency sweeps."""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import ClassVar

import numpy as np

from stewart.core._jit import trajectories as jit
from stewart.core.channels import Motion
from stewart.core.kinematics import PlatformSpec
from stewart.core.parallel import run_rows
from stewart.core.sampling import Parameters
from stewart.core.spec import check_integer, check_number
from stewart.core.trajectories.base import SampledSpec, check_ranges, pose_bounds


class SinesFamily(SampledSpec):
    """A family whose DOFs are sums of sinusoids: parameters amplitude, omega = 2πf and phase, each (n, K, 6).

    Its motion, stroke check and samples run in compiled kernels. Subclasses give `components`, K.
    """

    components: int  # a dataclass field of each subclass

    def unit_shape(self, duration: float) -> tuple[int, ...]:
        return (3, self.components, 6)

    def check(self) -> None:
        super().check()
        check_integer("trajectory.components", self.components, 1)

    def motion(self, home: np.ndarray, params: Parameters, t: np.ndarray) -> Motion:
        n, steps = len(params), t.shape[0]
        pose, rate, accel = (np.empty((n, steps, 6)) for _ in range(3))
        arrays = (params["amplitude"], params["omega"], params["phase"])
        run_rows(jit.sine_motion_kernel, (*arrays, pose, rate, accel), home, t, min_rows=8)
        return pose, rate, accel

    def first_within_stroke(self, platform: PlatformSpec, params: Parameters, n_steps: int, dt: float) -> np.ndarray:
        accepted = np.empty(params["amplitude"].shape[0], dtype=np.int64)
        low, high = platform.leg_limits
        run_rows(
            jit.first_within_stroke_kernel,
            (params["amplitude"], params["omega"], params["phase"], accepted),
            platform.home_pose,
            float(dt),
            int(n_steps),
            platform.base_joints,
            platform.platform_joints,
            low,
            high,
            min_rows=1,
        )
        return accepted


@dataclass
class SineSpec(SinesFamily):
    """The paper's random sines (conf/trajectory/sine.yaml, multisine.yaml): K sinusoids a DOF.

    Ranges are [min, max], drawn uniformly: amplitudes in m and deg, frequencies in Hz, phases in deg.
    """

    kind: ClassVar[str] = "sine"

    components: int
    position_amplitude: tuple[float, float]
    attitude_amplitude_deg: tuple[float, float]
    frequency_hz: tuple[float, float]
    phase_deg: tuple[float, float]

    def check(self) -> None:
        super().check()
        check_ranges(self, ("position_amplitude", "attitude_amplitude_deg"), 0.0)
        check_ranges(self, ("frequency_hz", "phase_deg"))
        if self.frequency_hz[0] <= 0:
            raise ValueError(f"trajectory.frequency_hz must be positive, got {self.frequency_hz}")

    def scale(self, unit: np.ndarray, duration: float) -> Parameters:
        low, high = pose_bounds(self.position_amplitude, self.attitude_amplitude_deg)
        f_lo, f_hi = self.frequency_hz
        p_lo, p_hi = np.deg2rad(self.phase_deg)
        return Parameters(
            {
                "amplitude": low + (high - low) * unit[..., 0, :, :],
                "omega": 2 * np.pi * (f_lo + (f_hi - f_lo) * unit[..., 1, :, :]),
                "phase": p_lo + (p_hi - p_lo) * unit[..., 2, :, :],
            }
        )


@dataclass
class ContinuumSpec(SineSpec):
    """Sines between and beyond the families (conf/trajectory/continuum.yaml): as ``sine``, each frequency
    log-uniform over `frequency_hz`, each amplitude's range scaled by min(1, (knee_hz / f)²), so a fast sine
    accelerates no harder than one at the knee: for an estimator that interpolates across bands."""

    kind: ClassVar[str] = "continuum"

    knee_hz: float

    def check(self) -> None:
        super().check()
        check_number("trajectory.knee_hz", self.knee_hz, 0.0, strict=True)

    def scale(self, unit: np.ndarray, duration: float) -> Parameters:
        linear = super().scale(unit, duration)
        f_lo, f_hi = self.frequency_hz
        frequency = f_lo * (f_hi / f_lo) ** unit[..., 1, :, :]
        cap = np.minimum(1.0, (self.knee_hz / frequency) ** 2)
        return Parameters(
            {"amplitude": linear["amplitude"] * cap, "omega": 2 * np.pi * frequency, "phase": linear["phase"]}
        )


@dataclass
class SmoothRandomSpec(SinesFamily):
    """Band-limited random motion (conf/trajectory/smooth_random.yaml): per DOF, `components` sinusoids at
    frequencies uniform in `band_hz`, random phases and equal amplitudes, scaled so the DOF's RMS is
    drawn uniformly from `position_rms` (m) or `attitude_rms_deg` (deg)."""

    kind: ClassVar[str] = "smooth_random"

    components: int
    band_hz: tuple[float, float]
    position_rms: tuple[float, float]
    attitude_rms_deg: tuple[float, float]

    def check(self) -> None:
        super().check()
        check_ranges(self, ("position_rms", "attitude_rms_deg"), 0.0)
        check_ranges(self, ("band_hz",))
        if self.band_hz[0] <= 0:
            raise ValueError(f"trajectory.band_hz must be positive, got {self.band_hz}")

    def scale(self, unit: np.ndarray, duration: float) -> Parameters:
        low, high = pose_bounds(self.position_rms, self.attitude_rms_deg)
        rms = low + (high - low) * unit[..., 0, :1, :]  # one RMS a DOF
        f_lo, f_hi = self.band_hz
        omega = 2 * np.pi * (f_lo + (f_hi - f_lo) * unit[..., 1, :, :])
        amplitude = np.broadcast_to(rms * math.sqrt(2.0 / self.components), omega.shape)  # K equal sines: RMS = rms
        return Parameters(
            {"amplitude": np.ascontiguousarray(amplitude), "omega": omega, "phase": 2 * np.pi * unit[..., 2, :, :]}
        )


@dataclass
class ChirpSpec(SampledSpec):
    """A linear frequency sweep (conf/trajectory/chirp.yaml): per DOF A sin(φ(t)), with φ'(t) = 2π f(t) and
    f rising from `start_hz` at t = 0 to `end_hz` at the trajectory's end. Amplitude and phase are
    uniform in their [min, max] (m, deg)."""

    kind: ClassVar[str] = "chirp"

    position_amplitude: tuple[float, float]
    attitude_amplitude_deg: tuple[float, float]
    start_hz: float
    end_hz: float
    phase_deg: tuple[float, float]

    def check(self) -> None:
        super().check()
        check_ranges(self, ("position_amplitude", "attitude_amplitude_deg"), 0.0)
        check_ranges(self, ("phase_deg",))
        check_number("trajectory.start_hz", self.start_hz, 0.0)
        check_number("trajectory.end_hz", self.end_hz, 0.0)
        if self.end_hz < self.start_hz:
            raise ValueError(
                f"trajectory.end_hz ({self.end_hz}) must not be below trajectory.start_hz ({self.start_hz})"
            )

    def unit_shape(self, duration: float) -> tuple[int, ...]:
        return (2, 6)

    def scale(self, unit: np.ndarray, duration: float) -> Parameters:
        low, high = pose_bounds(self.position_amplitude, self.attitude_amplitude_deg)
        p_lo, p_hi = np.deg2rad(self.phase_deg)
        return Parameters(
            {
                "amplitude": low + (high - low) * unit[..., 0, :],
                "phase": p_lo + (p_hi - p_lo) * unit[..., 1, :],
                "duration": np.full(unit.shape[:-2], max(duration, np.finfo(float).tiny)),
            }
        )

    def motion(self, home: np.ndarray, params: Parameters, t: np.ndarray) -> Motion:
        amplitude, phase = params["amplitude"][:, None, :], params["phase"][:, None, :]
        sweep = (self.end_hz - self.start_hz) / params["duration"][:, None, None]  # Hz/s
        time = t[None, :, None]
        angle = phase + 2 * np.pi * (self.start_hz * time + sweep * time**2 / 2)
        rate_of_angle = 2 * np.pi * (self.start_hz + sweep * time)  # φ'
        sin, cos = np.sin(angle), np.cos(angle)
        pose = home + amplitude * sin
        rate = amplitude * cos * rate_of_angle
        accel = amplitude * (cos * 2 * np.pi * sweep - sin * rate_of_angle**2)
        return pose, rate, accel
