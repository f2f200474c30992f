"""``point_to_point``: minimum-jerk moves between random poses, with dwells in between."""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import ClassVar

import numpy as np

from stewart.core.channels import Motion
from stewart.core.sampling import Parameters
from stewart.core.spec import check_number
from stewart.core.trajectories.base import SampledSpec, check_ranges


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
        check_ranges(self, ("dwell_s",), 0.0)
        check_ranges(self, ("move_s",))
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
        s, ds, dds = self.profile(tau, params, k)
        origin = offset[rows, k]
        step = np.where(moving[..., None], offset[rows, np.minimum(k + 1, moves)] - origin, 0.0)
        scale = np.where(moving, length, 1.0)[..., None]
        return home + origin + step * s, step * ds / scale, step * dds / scale**2

    def profile(self, tau: np.ndarray, params: Parameters, move: np.ndarray) -> tuple[np.ndarray, ...]:
        """The fraction of its move done at τ (n, T, 1) in [0, 1] of move `move` (n, T), and its first and second
        derivatives in τ: minimum jerk, s(τ) = 10τ³ − 15τ⁴ + 6τ⁵, so s', s'' vanish at τ = 0 and 1."""
        s = tau**3 * (10 - 15 * tau + 6 * tau**2)
        return s, 30 * tau**2 * (1 - tau) ** 2, 60 * tau * (1 - tau) * (1 - 2 * tau)
