"""Fixtures and helpers shared by the tests of this folder."""

from dataclasses import replace

import pytest

from stewart.config.compose import compose
from stewart.core.trajectories import TrajectorySpec
from stewart.data.dataset import build_dataset
from stewart.data.spec import DataSpec

SMOKE_DATA = DataSpec.from_config(compose(["data=smoke", "data.cache_dir=null"]).data)  # 12 × 50 steps, batches of 4


@pytest.fixture
def spec(tmp_path):
    return replace(SMOKE_DATA, cache_dir=str(tmp_path / "cache"))


SINE = TrajectorySpec.from_config(compose().trajectory)  # the paper's process


def build_sine(platform, spec, seed=0):
    return build_dataset(platform, SINE, spec, seed)
