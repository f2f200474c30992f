"""Random-stream namespaces: each consumer of a seed draws from its own ``SeedSequence`` spawn key.

A new consumer takes a new namespace, so it never shifts the numbers another one draws: the same
config and seed give the same trajectories, split and noise, whatever else was added since.
"""

from __future__ import annotations

from enum import IntEnum

import numpy as np


class Stream(IntEnum):
    """The first element of every spawn key under a run's (or a suite family's) seed."""

    TRAJECTORY = 0  # (TRAJECTORY, i): trajectory i's candidates
    SPLIT = 1  # (SPLIT,): the train/val/test permutation
    MIXTURE = 2  # (MIXTURE, i): which member family trajectory i of a mixture comes from
    SUITE_SENSOR = 3  # (SUITE_SENSOR, sensor): a suite's sensor noise
    SENSOR_NOISE = 4  # (SENSOR_NOISE, i, draw): a run's sensor noise, draw 0 fixed, 1 + epoch in training
    SWITCHING = 5  # (SWITCHING, i, attempt): a switching trajectory's segments; (SWITCHING,): its members' seed


def seed_sequence(seed: int, stream: Stream, *key: int) -> np.random.SeedSequence:
    """The seed sequence of `stream` under `seed`, at the further spawn-key integers `key`."""
    return np.random.SeedSequence(seed, spawn_key=(int(stream), *(int(k) for k in key)))


def generator(seed: int, stream: Stream, *key: int) -> np.random.Generator:
    """A generator on :func:`seed_sequence`."""
    return np.random.default_rng(seed_sequence(seed, stream, *key))
