"""``switching``: motion that changes character within one trajectory, as a real log does: consecutive segments,
each a member family's motion (a sine, a move and dwell, a chirp, band-limited motion, …), the next fading in
over a blend, so one trajectory holds a hop of band or a quick move after slow motion."""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import ClassVar

import numpy as np

from stewart.core.channels import Motion
from stewart.core.kinematics import PlatformSpec, inverse_kinematics
from stewart.core.sampling import Draws, Parameters, time_grid
from stewart.core.spec import check_integer, check_number
from stewart.core.streams import Stream, generator, seed_sequence
from stewart.core.trajectories.base import TrajectorySpec, check_members, check_ranges


def smoothstep(x: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The quintic step 6x⁵ − 15x⁴ + 10x³ (0 below 0, 1 above 1) and its first two derivatives in x: with zero
    slope and curvature at both ends, a blend through it keeps pose, rate and acceleration continuous."""
    x = np.clip(x, 0.0, 1.0)
    return x**3 * (10 - 15 * x + 6 * x**2), 30 * x**2 * (1 - x) ** 2, 60 * x * (1 - x) * (1 - 2 * x)


@dataclass
class SwitchingSpec(TrajectorySpec):
    """Segments of `segment_s` s (uniform), each the motion of a member family picked by `weights`, each member
    trajectory whole and inside the stroke by itself (conf/trajectory/switching.yaml). Around each boundary the
    next segment fades in over `blend_s` s through :func:`smoothstep`: pose = Σ wⱼ(t) pⱼ(t), the weights summing
    to 1, its rates and accelerations by the product rule. A candidate whose blend leaves the stroke is drawn
    again (`max_draws`)."""

    kind: ClassVar[str] = "switching"

    members: dict[str, TrajectorySpec]
    weights: dict[str, float]
    segment_s: tuple[float, float]
    blend_s: float
    max_draws: int

    def check(self) -> None:
        super().check()
        check_members(self.members, self.weights)
        check_ranges(self, ("segment_s",))
        check_number("trajectory.blend_s", self.blend_s, 0.0, strict=True)
        if not self.segment_s[0] > self.blend_s:
            raise ValueError(
                f"trajectory.segment_s must be longer than trajectory.blend_s ({self.blend_s:g} s), got"
                f" {list(self.segment_s)}"
            )
        check_integer("trajectory.max_draws", self.max_draws, 1)

    def check_duration(self, duration: float) -> None:
        for member in self.members.values():
            member.check_duration(duration)

    def slots(self, duration: float) -> int:
        """Segments enough to fill `duration` s even when every one is as short as allowed."""
        return math.ceil(duration / self.segment_s[0]) + 1

    def _layout(self, seed: int, index: int, attempt: int, slots: int) -> tuple[np.ndarray, np.ndarray]:
        """Attempt `attempt` of trajectory `index`: its segments' boundaries (slots + 1,) s and members (slots,)."""
        stream = generator(seed, Stream.SWITCHING, index, attempt)
        lengths = stream.uniform(*self.segment_s, slots)
        weights = np.array([self.weights[key] for key in self.members])
        choice = stream.choice(len(weights), size=slots, p=weights / weights.sum())
        return np.concatenate([[0.0], np.cumsum(lengths)]), choice

    def draw(self, platform: PlatformSpec, n_steps: int, dt: float, seed: int, indices: np.ndarray) -> Draws:
        duration, n = (n_steps - 1) * dt, len(indices)
        slots = self.slots(duration)
        member_seed = int(seed_sequence(seed, Stream.SWITCHING).generate_state(1)[0])  # members' own streams
        arrays: dict[str, np.ndarray] = {"edges": np.empty((n, slots + 1)), "choice": np.empty((n, slots))}
        candidates = np.zeros(n, dtype=np.int64)
        pending = np.arange(n)
        t = time_grid(n_steps, dt)
        for attempt in range(self.max_draws):
            for name, value in arrays.items():
                if "." in name:  # a member's: drawn again for this attempt's segments only
                    value[pending] = np.nan
            for row in pending:
                arrays["edges"][row], arrays["choice"][row] = self._layout(seed, int(indices[row]), attempt, slots)
            for k, (key, spec) in enumerate(self.members.items()):
                rows, slot = np.nonzero(arrays["choice"][pending] == k)
                ids = (indices[pending[rows]] * self.max_draws + attempt) * slots + slot
                drawn = spec.draw(platform, n_steps, dt, member_seed, ids).parameters
                for name, value in drawn.arrays.items():
                    full = arrays.setdefault(f"{key}.{name}", np.full((n, slots, *value.shape[1:]), np.nan))
                    full[pending[rows], slot] = value
            candidates[pending] += 1
            pose = self.motion(platform.home_pose, Parameters(arrays).take(pending), t)[0]
            outside = platform.check_stroke(inverse_kinematics(platform, pose)).any(axis=(1, 2))
            pending = pending[outside]
            if not pending.size:
                return Draws(Parameters(arrays), candidates)
        raise ValueError(
            f"trajectory.max_draws: trajectory {indices[pending[0]]} of the switching family found no blend within"
            f" the stroke in {self.max_draws} draws; lower its members' amplitudes or raise trajectory.max_draws"
        )

    def motion(self, home: np.ndarray, params: Parameters, t: np.ndarray) -> Motion:
        edges, choice = params["edges"], params["choice"].astype(np.int64)
        # u[j]: how far segment j has faded in (1 for the first); segment j's weight is u[j] - u[j + 1]
        steps = [smoothstep((t[None] - edges[:, j, None]) / self.blend_s + 0.5) for j in range(1, edges.shape[1])]
        ones, zeros = np.ones((len(edges), len(t))), np.zeros((len(edges), len(t)))
        fades = [(ones, zeros, zeros), *((u, du / self.blend_s, ddu / self.blend_s**2) for u, du, ddu in steps)]
        fades.append((zeros, zeros, zeros))
        pose, rate, accel = (np.zeros((len(edges), len(t), 6)) for _ in range(3))
        for j in range(choice.shape[1]):
            w, dw, ddw = (a[..., None] - b[..., None] for a, b in zip(fades[j], fades[j + 1], strict=True))
            for k, (key, spec) in enumerate(self.members.items()):
                rows = np.flatnonzero(choice[:, j] == k)
                if not rows.size:
                    continue
                prefix = f"{key}."
                part = {name[len(prefix) :]: v[rows, j] for name, v in params.arrays.items() if name.startswith(prefix)}
                p, v, a = spec.motion(home, Parameters(part), t)
                pose[rows] += w[rows] * p
                rate[rows] += dw[rows] * p + w[rows] * v
                accel[rows] += ddw[rows] * p + 2 * dw[rows] * v + w[rows] * a
        return pose, rate, accel
