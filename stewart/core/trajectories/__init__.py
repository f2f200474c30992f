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
- ``switching``: segments of member families within one trajectory, each fading into the next;
- ``mixture``: each trajectory drawn from one member family, picked by weight.
"""

from __future__ import annotations

from collections.abc import Iterator
from dataclasses import dataclass
from typing import ClassVar

import numpy as np

from stewart.core.channels import Motion
from stewart.core.kinematics import PlatformSpec
from stewart.core.sampling import Draws, Parameters
from stewart.core.streams import Stream, generator
from stewart.core.trajectories.base import GENERATOR_VERSION, SampledSpec, TrajectorySpec, check_members, draw, motion
from stewart.core.trajectories.moves import PointToPointSpec
from stewart.core.trajectories.sealed import CruiseSpec, DriftSpec, HopsSpec, PlateauSpec
from stewart.core.trajectories.sines import ChirpSpec, ContinuumSpec, SinesFamily, SineSpec, SmoothRandomSpec
from stewart.core.trajectories.switching import SwitchingSpec

__all__ = [
    "FAMILIES",
    "GENERATOR_VERSION",
    "ChirpSpec",
    "ContinuumSpec",
    "CruiseSpec",
    "DriftSpec",
    "HopsSpec",
    "MixtureSpec",
    "PlateauSpec",
    "PointToPointSpec",
    "SampledSpec",
    "SineSpec",
    "SinesFamily",
    "SmoothRandomSpec",
    "SwitchingSpec",
    "TrajectorySpec",
    "draw",
    "motion",
]


@dataclass
class MixtureSpec(TrajectorySpec):
    """A weighted mix of families (conf/trajectory/mixture.yaml): trajectory i comes from the member that
    its own stream of (seed, i) picks by `weights`, drawn as that member draws its trajectory i."""

    kind: ClassVar[str] = "mixture"

    members: dict[str, TrajectorySpec]
    weights: dict[str, float]

    def check(self) -> None:
        super().check()
        check_members(self.members, self.weights)
        for key, member in self.members.items():
            if isinstance(member, MixtureSpec):
                raise ValueError(f"trajectory.members.{key}: a mixture's members are families, not mixtures")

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
