"""Shared fixtures: the paper's configuration, seeded randomness, and an independent IK to check against."""

from collections.abc import Callable

import numpy as np
import pytest

from stewart.kinematics import PlatformSpec
from stewart.metrics import EvalSpec
from stewart.settings import RunSpec, compose
from stewart.trajectories import TrajectorySpec

PAPER = RunSpec.from_config(compose())  # the composed defaults: the paper's configuration, from conf/


@pytest.fixture(scope="session")
def platform() -> PlatformSpec:
    return PAPER.platform


@pytest.fixture(scope="session")
def process() -> TrajectorySpec:
    """The paper's sine process (conf/trajectory/sine.yaml)."""
    return PAPER.trajectory


@pytest.fixture(scope="session")
def protocol() -> EvalSpec:
    """The paper's test protocol (conf/eval/paper.yaml)."""
    return PAPER.eval


@pytest.fixture
def rng() -> np.random.Generator:
    return np.random.default_rng(12345)


@pytest.fixture
def workspace_poses(platform: PlatformSpec, rng: np.random.Generator) -> Callable[[int], np.ndarray]:
    """n random poses within ±0.1 m and ±15° of home, (n, 6)."""

    def sample(n: int) -> np.ndarray:
        half_range = np.array([0.1, 0.1, 0.1, *np.deg2rad([15.0] * 3)])
        return platform.home_pose + rng.uniform(-1.0, 1.0, (n, 6)) * half_range

    return sample


def rotation_from_elementary(roll: float, pitch: float, yaw: float) -> np.ndarray:
    """Rz(yaw) @ Ry(pitch) @ Rx(roll), each elementary rotation written out (eq. 2-3)."""
    ca, sa, cb, sb, cg, sg = np.cos(roll), np.sin(roll), np.cos(pitch), np.sin(pitch), np.cos(yaw), np.sin(yaw)
    rx = np.array([[1, 0, 0], [0, ca, -sa], [0, sa, ca]])
    ry = np.array([[cb, 0, sb], [0, 1, 0], [-sb, 0, cb]])
    rz = np.array([[cg, -sg, 0], [sg, cg, 0], [0, 0, 1]])
    return rz @ ry @ rx


def direct_leg_lengths(platform: PlatformSpec, pose: np.ndarray) -> np.ndarray:
    """Leg lengths of one pose (6,), one leg at a time from elementary rotations (eq. 2-6, 2-7)."""
    x, y, z, roll, pitch, yaw = pose
    rotation = rotation_from_elementary(roll, pitch, yaw)
    lengths = []
    for leg in range(6):
        theta_b = np.deg2rad(platform.base_angles_deg[leg])
        theta_p = np.deg2rad(platform.platform_angles_deg[leg])
        base = platform.base_radius * np.array([np.cos(theta_b), np.sin(theta_b), 0.0])
        joint = platform.platform_radius * np.array([np.cos(theta_p), np.sin(theta_p), 0.0])
        lengths.append(np.linalg.norm(rotation @ joint + np.array([x, y, z]) - base))
    return np.array(lengths)
