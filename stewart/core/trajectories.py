"""Pose trajectory families with analytic derivatives (docs/spec.md, "Training data"; docs/data.md).

A family is the `trajectory` config group's choice: its `name` picks the class, and each class has
its own validated parameters. Every family gives pose, pose rate and pose acceleration analytically,
rejects a candidate that drives any leg outside the stroke at any time step and draws again, and
draws trajectory i from its own random stream of (seed, i) only, so trajectory i is the same
whatever the total count, batch or chunk it is generated in.

- ``sine``: the paper's process, each DOF the home pose plus K sinusoids A sin(2π f t + φ)
  (``multisine`` is this family with K > 1);
- ``chirp``: one sinusoid per DOF whose frequency sweeps linearly from start_hz to end_hz;
- ``point_to_point``: minimum-jerk moves between random poses, with dwells in between;
- ``smooth_random``: band-limited random motion, many random-phase sinusoids spread over a band;
- ``continuum``: sines log-uniform over a wide band, the fast ones' amplitudes capped, between and beyond the rest;
- ``mixture``: each trajectory drawn from one member family, picked by weight.
"""

from __future__ import annotations

import math
from abc import ABC, abstractmethod
from collections.abc import Iterator
from dataclasses import dataclass
from typing import ClassVar

import numpy as np

from stewart.core._jit import trajectories as jit
from stewart.core.channels import Motion
from stewart.core.kinematics import PlatformSpec, inverse_kinematics
from stewart.core.parallel import run_rows
from stewart.core.sampling import Draws, Parameters, time_grid, trajectory_stream
from stewart.core.spec import Polymorphic, Spec, check_integer, check_number, is_number
from stewart.core.streams import Stream, generator

# Bump when a family's sampling scheme changes: it is part of every dataset cache key.
GENERATOR_VERSION = 1


# Candidates drawn per round. The stream is consumed candidate by candidate, so
# this changes speed, not which trajectory is drawn.
_CANDIDATES_PER_ROUND = 16


def draw(
    platform: PlatformSpec, process: TrajectorySpec, n_steps: int, dt: float, seed: int, indices: np.ndarray
) -> Draws:
    """Trajectories `indices` of `process` under `seed`, n_steps × dt s long, every leg inside the stroke at every step.

    Raises ValueError naming the key if the process cannot fill that duration, or
    if a trajectory finds no candidate within the stroke in ``trajectory.max_draws``.
    """
    process.check_duration((n_steps - 1) * dt)
    return process.draw(platform, n_steps, dt, seed, np.asarray(indices, dtype=np.int64))


def motion(platform: PlatformSpec, process: TrajectorySpec, params: Parameters, t: np.ndarray) -> Motion:
    """Pose, pose rate and pose acceleration of each trajectory at times t (T,) s: each (n, T, 6), analytic."""
    return process.motion(platform.home_pose, params, np.ascontiguousarray(t, dtype=np.float64))


@dataclass
class TrajectorySpec(Polymorphic, ABC):
    """A trajectory family (`trajectory` config group, conf/trajectory/): `name` picks the family."""

    group: ClassVar[str] = "trajectory"
    registry: ClassVar[dict[str, type[Polymorphic]]] = {}

    name: str

    def check_duration(self, duration: float) -> None:
        """ValueError naming the key if trajectories `duration` s long cannot hold this family's motion."""

    @abstractmethod
    def draw(self, platform: PlatformSpec, n_steps: int, dt: float, seed: int, indices: np.ndarray) -> Draws:
        """Trajectories `indices` under `seed`, every leg inside the stroke at every step k dt, k < n_steps."""

    @abstractmethod
    def motion(self, home: np.ndarray, params: Parameters, t: np.ndarray) -> Motion:
        """Pose, rate and acceleration (n, T, 6) of each trajectory at times t (T,), about the home pose (6,)."""

    def parts(self, params: Parameters) -> Iterator[tuple[np.ndarray | slice, TrajectorySpec, Parameters]]:
        """(rows, family, their parameters) for each family the trajectories come from: here, one."""
        yield slice(None), self, params


@dataclass
class SampledSpec(TrajectorySpec):
    """A family that draws candidates from uniform numbers and keeps the first inside the stroke."""

    max_draws: int

    def check(self) -> None:
        super().check()
        check_integer("trajectory.max_draws", self.max_draws, 1)

    @abstractmethod
    def unit_shape(self, duration: float) -> tuple[int, ...]:
        """The shape of the uniform [0, 1) numbers one candidate of a `duration` s trajectory takes."""

    @abstractmethod
    def scale(self, unit: np.ndarray, duration: float) -> Parameters:
        """Map uniform draws (..., *unit_shape) onto this family's parameters, leading shape kept."""

    def first_within_stroke(self, platform: PlatformSpec, params: Parameters, n_steps: int, dt: float) -> np.ndarray:
        """Candidates (P, C, …) -> (P,): index of the first candidate whose legs stay in the stroke, or -1.

        Candidate c is evaluated only for the rows that no earlier candidate settled.
        """
        n, count = params[next(iter(params.arrays))].shape[:2]
        accepted = np.full(n, -1, dtype=np.int64)
        t = time_grid(n_steps, dt)
        for c in range(count):
            pending = np.flatnonzero(accepted < 0)
            if not pending.size:
                break
            candidate = Parameters({key: value[pending, c] for key, value in params.arrays.items()})
            pose = self.motion(platform.home_pose, candidate, t)[0]
            inside = ~platform.check_stroke(inverse_kinematics(platform, pose)).any(axis=(1, 2))
            accepted[pending[inside]] = c
        return accepted

    def draw(self, platform: PlatformSpec, n_steps: int, dt: float, seed: int, indices: np.ndarray) -> Draws:
        duration = (n_steps - 1) * dt
        shape = self.unit_shape(duration)
        streams = [trajectory_stream(seed, int(i)) for i in indices]
        chosen = np.empty((len(indices), *shape))
        candidates = np.zeros(len(indices), dtype=np.int64)
        pending = np.arange(len(indices))
        low, high = platform.leg_limits
        drawn = 0
        while pending.size:
            block = min(_CANDIDATES_PER_ROUND, self.max_draws - drawn)
            if block <= 0:
                tried = drawn * pending.size + candidates.sum()
                raise ValueError(
                    f"trajectory.max_draws: trajectory {indices[pending[0]]} found no candidate within the stroke "
                    f"[{low}, {high}] m in {self.max_draws} draws ({pending.size} of {len(indices)} trajectories "
                    f"unfinished, acceptance {(len(indices) - pending.size) / tried:.2%}). Lower the trajectory "
                    "amplitudes, widen platform.stroke or raise trajectory.max_draws."
                )
            unit = np.stack([streams[p].random((block, *shape)) for p in pending])
            accepted = self.first_within_stroke(platform, self.scale(unit, duration), n_steps, dt)
            done = accepted >= 0
            rows = pending[done]
            chosen[rows] = unit[np.flatnonzero(done), accepted[done]]
            candidates[rows] = drawn + accepted[done] + 1
            pending = pending[~done]
            drawn += block
        return Draws(self.scale(chosen, duration), candidates)


def _check_ranges(spec: Spec, keys: tuple[str, ...], minimum: float | None = None) -> None:
    """ValueError naming the key unless each of `keys` is [min, max], finite, min ≤ max, min ≥ `minimum`."""
    for key in keys:
        value = getattr(spec, key)
        if not (isinstance(value, tuple) and len(value) == 2 and all(map(is_number, value))):
            raise ValueError(f"trajectory.{key} must be [min, max], two finite numbers, got {value!r}")
        if value[0] > value[1]:
            raise ValueError(f"trajectory.{key}: min {value[0]} > max {value[1]}")
        if minimum is not None and value[0] < minimum:
            raise ValueError(f"trajectory.{key} must not be below {minimum}, got {value}")


def _pose_bounds(position: tuple[float, float], attitude_deg: tuple[float, float]) -> tuple[np.ndarray, np.ndarray]:
    """Per-DOF [low, high] of a quantity given for positions (m) and attitudes (deg), attitudes in rad."""
    low = np.array([position[0]] * 3 + [math.radians(attitude_deg[0])] * 3)
    high = np.array([position[1]] * 3 + [math.radians(attitude_deg[1])] * 3)
    return low, high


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
        _check_ranges(self, ("position_amplitude", "attitude_amplitude_deg"), 0.0)
        _check_ranges(self, ("frequency_hz", "phase_deg"))
        if self.frequency_hz[0] <= 0:
            raise ValueError(f"trajectory.frequency_hz must be positive, got {self.frequency_hz}")

    def scale(self, unit: np.ndarray, duration: float) -> Parameters:
        low, high = _pose_bounds(self.position_amplitude, self.attitude_amplitude_deg)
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
        _check_ranges(self, ("position_rms", "attitude_rms_deg"), 0.0)
        _check_ranges(self, ("band_hz",))
        if self.band_hz[0] <= 0:
            raise ValueError(f"trajectory.band_hz must be positive, got {self.band_hz}")

    def scale(self, unit: np.ndarray, duration: float) -> Parameters:
        low, high = _pose_bounds(self.position_rms, self.attitude_rms_deg)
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
        _check_ranges(self, ("position_amplitude", "attitude_amplitude_deg"), 0.0)
        _check_ranges(self, ("phase_deg",))
        check_number("trajectory.start_hz", self.start_hz, 0.0)
        check_number("trajectory.end_hz", self.end_hz, 0.0)
        if self.end_hz < self.start_hz:
            raise ValueError(
                f"trajectory.end_hz ({self.end_hz}) must not be below trajectory.start_hz ({self.start_hz})"
            )

    def unit_shape(self, duration: float) -> tuple[int, ...]:
        return (2, 6)

    def scale(self, unit: np.ndarray, duration: float) -> Parameters:
        low, high = _pose_bounds(self.position_amplitude, self.attitude_amplitude_deg)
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


@dataclass
class PointToPointSpec(SampledSpec):
    """Positioning moves (conf/trajectory/point_to_point.yaml): dwell at a pose, move to the next on a
    minimum-jerk profile (zero rate and acceleration at both ends, so the acceleration is continuous),
    dwell, and so on. Each waypoint is home ± `position_amplitude` (m) and ± `attitude_amplitude_deg`
    (deg), uniform; move and dwell durations are uniform in `move_s` and `dwell_s`, both scaled down alike for a
    trajectory shorter than the longest dwell and move (:meth:`fit`)."""

    kind: ClassVar[str] = "point_to_point"

    position_amplitude: float
    attitude_amplitude_deg: float
    move_s: tuple[float, float]
    dwell_s: tuple[float, float]

    def check(self) -> None:
        super().check()
        check_number("trajectory.position_amplitude", self.position_amplitude, 0.0)
        check_number("trajectory.attitude_amplitude_deg", self.attitude_amplitude_deg, 0.0)
        _check_ranges(self, ("dwell_s",), 0.0)
        _check_ranges(self, ("move_s",))
        if self.move_s[0] <= 0:
            raise ValueError(f"trajectory.move_s must be positive durations, got {self.move_s}")

    def fit(self, duration: float) -> float:
        """The factor on both duration ranges for a trajectory of `duration` s: 1, or less for one shorter than
        the longest dwell and move together, so a short trajectory still moves."""
        return min(1.0, duration / (self.dwell_s[1] + self.move_s[1]))

    def _moves(self, duration: float) -> int:
        """Moves enough to fill `duration` even when every move and dwell is as short as allowed."""
        return math.ceil(duration / (self.fit(duration) * (self.move_s[0] + self.dwell_s[0]))) + 1

    def unit_shape(self, duration: float) -> tuple[int, ...]:
        moves = self._moves(duration)
        return ((moves + 1) * 6 + moves + (moves + 1),)

    def scale(self, unit: np.ndarray, duration: float) -> Parameters:
        moves = self._moves(duration)
        lead = unit.shape[:-1]
        half = np.array([self.position_amplitude] * 3 + [math.radians(self.attitude_amplitude_deg)] * 3)
        points = unit[..., : (moves + 1) * 6].reshape(*lead, moves + 1, 6)
        move = unit[..., (moves + 1) * 6 : (moves + 1) * 6 + moves]
        dwell = unit[..., (moves + 1) * 6 + moves :]
        return Parameters(
            {
                "offset": (2 * points - 1) * half,  # waypoint - home
                "move": self.fit(duration) * (self.move_s[0] + (self.move_s[1] - self.move_s[0]) * move),
                "dwell": self.fit(duration) * (self.dwell_s[0] + (self.dwell_s[1] - self.dwell_s[0]) * dwell),
            }
        )

    def motion(self, home: np.ndarray, params: Parameters, t: np.ndarray) -> Motion:
        offset, move, dwell = params["offset"], params["move"], params["dwell"]
        n, moves = move.shape
        # segments dwell 0, move 0, dwell 1, …, dwell M: their durations and end times, (n, 2M + 1)
        durations = np.empty((n, 2 * moves + 1))
        durations[:, 0::2], durations[:, 1::2] = dwell, move
        ends = np.cumsum(durations, axis=1)
        segment = np.minimum((t[None, :, None] >= ends[:, None, :]).sum(axis=2), 2 * moves)  # (n, T)
        rows = np.arange(n)[:, None]
        start = np.take_along_axis(ends - durations, segment, axis=1)
        length = np.take_along_axis(durations, segment, axis=1)
        moving = segment % 2 == 1
        k = segment // 2  # the waypoint the segment starts from
        tau = np.where(moving, np.clip((t[None, :] - start) / length, 0.0, 1.0), 0.0)[..., None]
        # minimum jerk: s(τ) = 10τ³ − 15τ⁴ + 6τ⁵, so s', s'' vanish at τ = 0 and 1
        s = tau**3 * (10 - 15 * tau + 6 * tau**2)
        ds = 30 * tau**2 * (1 - tau) ** 2
        dds = 60 * tau * (1 - tau) * (1 - 2 * tau)
        origin = offset[rows, k]
        step = np.where(moving[..., None], offset[rows, np.minimum(k + 1, moves)] - origin, 0.0)
        scale = np.where(moving, length, 1.0)[..., None]
        return home + origin + step * s, step * ds / scale, step * dds / scale**2


@dataclass
class MixtureSpec(TrajectorySpec):
    """A weighted mix of families (conf/trajectory/mixture.yaml): trajectory i comes from the member that
    its own stream of (seed, i) picks by `weights`, drawn as that member draws its trajectory i."""

    kind: ClassVar[str] = "mixture"

    members: dict[str, TrajectorySpec]
    weights: dict[str, float]

    def check(self) -> None:
        super().check()
        if not self.members:
            raise ValueError("trajectory.members must name at least one family")
        for key, member in self.members.items():
            if not isinstance(member, SampledSpec):
                raise ValueError(f"trajectory.members.{key}: a mixture's members are families, not mixtures")
        if set(self.weights) != set(self.members):
            raise ValueError(
                f"trajectory.weights must give one weight a member: members {sorted(self.members)}, "
                f"weights {sorted(self.weights)}"
            )
        for key, weight in self.weights.items():
            check_number(f"trajectory.weights.{key}", weight, 0.0)
        if not sum(self.weights.values()) > 0:
            raise ValueError(f"trajectory.weights must sum to a positive number, got {dict(self.weights)}")

    def check_duration(self, duration: float) -> None:
        for member in self.members.values():
            member.check_duration(duration)

    def choose(self, seed: int, indices: np.ndarray) -> np.ndarray:
        """The member (its position in `members`) of each trajectory, (n,) int, from its own stream."""
        weights = np.array([self.weights[key] for key in self.members])
        bounds = np.cumsum(weights / weights.sum())
        draws = [generator(seed, Stream.MIXTURE, i).random() for i in indices]
        return np.minimum(np.searchsorted(bounds, draws, side="right"), len(bounds) - 1)

    def draw(self, platform: PlatformSpec, n_steps: int, dt: float, seed: int, indices: np.ndarray) -> Draws:
        member = self.choose(seed, indices)
        arrays: dict[str, np.ndarray] = {"member": member.astype(np.float64)}
        candidates = np.zeros(len(indices), dtype=np.int64)
        for k, (key, spec) in enumerate(self.members.items()):
            rows = np.flatnonzero(member == k)
            drawn = spec.draw(platform, n_steps, dt, seed, indices[rows])  # none drawn: empty arrays, right shapes
            for name, value in drawn.parameters.arrays.items():
                full = np.full((len(indices), *value.shape[1:]), np.nan)  # NaN where another member draws
                full[rows] = value
                arrays[f"{key}.{name}"] = full
            candidates[rows] = drawn.candidates
        return Draws(Parameters(arrays), candidates)

    def parts(self, params: Parameters) -> Iterator[tuple[np.ndarray | slice, TrajectorySpec, Parameters]]:
        member = params["member"].astype(np.int64)
        for k, (key, spec) in enumerate(self.members.items()):
            rows = np.flatnonzero(member == k)
            if rows.size:
                prefix = f"{key}."
                mine = {
                    name[len(prefix) :]: value[rows] for name, value in params.arrays.items() if name.startswith(prefix)
                }
                yield rows, spec, Parameters(mine)

    def motion(self, home: np.ndarray, params: Parameters, t: np.ndarray) -> Motion:
        pose, rate, accel = (np.empty((len(params), t.shape[0], 6)) for _ in range(3))
        for rows, spec, part in self.parts(params):
            pose[rows], rate[rows], accel[rows] = spec.motion(home, part, t)
        return pose, rate, accel


FAMILIES = TrajectorySpec.registry  # name -> family class: sine, smooth_random, chirp, point_to_point, mixture
