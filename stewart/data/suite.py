"""Evaluation suites (``conf/suite/``): trajectory families, each with its count and seed, × sensor models.

:mod:`stewart.training.evaluate` scores a run on every (family, sensor) set of a suite with the metrics of
Tables 7-9, beside Newton-Raphson and the hybrid.
"""

from __future__ import annotations

import zlib
from dataclasses import dataclass, replace
from typing import ClassVar

import numpy as np

from stewart.core import channels
from stewart.core.kinematics import PlatformSpec
from stewart.core.sensors import SensorSpec
from stewart.core.spec import Spec, check_integer, check_number
from stewart.core.streams import Stream, generator
from stewart.core.trajectories import TrajectorySpec, draw
from stewart.data.samples import samples


@dataclass
class SuiteFamilySpec(Spec):
    """One family of a suite: its trajectory process (a conf/trajectory/ option), how many, from which seed."""

    process: TrajectorySpec
    trajectories: int
    seed: int

    def check(self) -> None:
        check_integer("suite.families.trajectories", self.trajectories, 1)
        check_integer("suite.families.seed", self.seed, 0)


@dataclass
class SuiteSpec(Spec):
    """An evaluation suite (`suite` config group, conf/suite/): families × sensors, trajectories of n_steps × dt s."""

    group: ClassVar[str] = "suite"

    name: str
    families: dict[str, SuiteFamilySpec]
    sensors: dict[str, SensorSpec]
    n_steps: int
    dt: float
    # Trajectories of each family, after the scored ones, that a baseline filter is tuned on, and after those,
    # that an oracle (a filter fitted to the family) is fitted on. No score uses either.
    validation_trajectories: int = 10
    oracle_trajectories: int = 100

    def check(self) -> None:
        if not self.families:
            raise ValueError("suite.families must name at least one trajectory family")
        if not self.sensors:
            raise ValueError("suite.sensors must name at least one sensor model")
        check_integer("suite.n_steps", self.n_steps, 2)
        check_number("suite.dt", self.dt, 0.0, strict=True)
        check_integer("suite.validation_trajectories", self.validation_trajectories, 1)
        check_integer("suite.oracle_trajectories", self.oracle_trajectories, 1)
        for key, family in self.families.items():
            try:
                family.process.check_duration((self.n_steps - 1) * self.dt)
            except ValueError as error:
                raise ValueError(f"suite.families.{key}: {error}") from None
        for key, sensor in self.sensors.items():
            try:
                sensor.check_steps(self.n_steps)
            except ValueError as error:
                raise ValueError(f"suite.sensors.{key}: {error}") from None


def sized(suite: SuiteSpec, trajectories: int) -> SuiteSpec:
    """`suite` with `trajectories` of each family in each of its parts (scored, validation, oracle)."""
    families = {key: replace(family, trajectories=trajectories) for key, family in suite.families.items()}
    return replace(suite, families=families, validation_trajectories=trajectories, oracle_trajectories=trajectories)


def family_set(
    platform: PlatformSpec, suite: SuiteSpec, family: str, part: str = "scored"
) -> tuple[np.ndarray, np.ndarray]:
    """Physical inputs and targets (N, T, 18) of one family's trajectories 0 … N-1 under its seed (`part`
    "scored"), or of the next `suite.validation_trajectories` ("validation") or, after those,
    `suite.oracle_trajectories` ("oracle")."""
    entry = suite.families[family]
    sizes = {  # in the order the parts follow each other
        "scored": entry.trajectories,
        "validation": suite.validation_trajectories,
        "oracle": suite.oracle_trajectories,
    }
    if part not in sizes:
        raise ValueError(f"part must be one of {list(sizes)}, got {part!r}")
    parts = list(sizes)
    first = sum(sizes[p] for p in parts[: parts.index(part)])
    indices = np.arange(first, first + sizes[part])
    drawn = draw(platform, entry.process, suite.n_steps, suite.dt, entry.seed, indices)
    return samples(platform, entry.process, drawn.parameters, suite.n_steps, suite.dt)


def measured(suite: SuiteSpec, family: str, sensor: str, inputs: np.ndarray, part: str = "scored") -> np.ndarray:
    """Exact leg inputs (N, T, 18) of one family's `part` as `sensor` reads them, with noise fixed by the
    family's seed (a stream of its own for each part)."""
    key = zlib.crc32(f"{sensor}{'' if part == 'scored' else '/' + part}".encode())
    stream = generator(suite.families[family].seed, Stream.SUITE_SENSOR, key)
    legs = suite.sensors[sensor].measure(channels.split(inputs), suite.dt, stream)
    return channels.join(*legs)
