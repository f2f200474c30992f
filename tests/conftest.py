"""Shared fixtures: the paper's configuration, seeded randomness, an independent IK to check against, and a
PostgreSQL server of the tests' own."""

import glob
import os
import pwd
import shutil
import signal
import socket
import subprocess
import tempfile
import time
from collections.abc import Callable, Iterator
from pathlib import Path

import numpy as np
import psycopg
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


def _postgres_bin() -> Path | None:
    """The folder of PostgreSQL's server programs: on PATH, or where Debian's packages put them."""
    found = shutil.which("initdb")
    candidates = [Path(found).parent] if found else []
    candidates += [Path(d) for d in sorted(glob.glob("/usr/lib/postgresql/*/bin"), reverse=True)]
    return next((d for d in candidates if (d / "initdb").exists() and (d / "postgres").exists()), None)


@pytest.fixture(scope="session")
def postgres_url() -> Iterator[str]:
    """A PostgreSQL database on 127.0.0.1: STEWART_TEST_POSTGRES_URL's (.ci/postgres), or a server this fixture
    starts from the installed binaries (as the `postgres` user when the tests run as root, which PostgreSQL
    refuses) and stops at the end; the test is skipped, saying why, where there is neither."""
    if url := os.environ.get("STEWART_TEST_POSTGRES_URL"):
        yield url
        return
    bin_dir = _postgres_bin()
    if bin_dir is None:
        pytest.skip("no PostgreSQL server (initdb) found: install postgresql or set STEWART_TEST_POSTGRES_URL")
    try:
        user = pwd.getpwnam("postgres") if os.getuid() == 0 else pwd.getpwuid(os.getuid())
    except KeyError:
        pytest.skip("PostgreSQL refuses to run as root, and there is no postgres user to run it as")
    as_user = None if os.getuid() != 0 else lambda: (os.setgid(user.pw_gid), os.setuid(user.pw_uid))
    root = Path(tempfile.mkdtemp(prefix="stewart-pg-"))
    os.chown(root, user.pw_uid, user.pw_gid)
    with socket.socket() as probe:  # a free port on loopback
        probe.bind(("127.0.0.1", 0))
        port = probe.getsockname()[1]
    quiet = {"stdout": subprocess.DEVNULL, "stderr": subprocess.DEVNULL, "preexec_fn": as_user}
    subprocess.run([bin_dir / "initdb", "-D", root / "data", "-U", "stewart", "--auth=trust"], check=True, **quiet)
    server = subprocess.Popen(
        [bin_dir / "postgres", "-D", root / "data", "-h", "127.0.0.1", "-p", str(port), "-k", root, "-c", "fsync=off"],
        **quiet,
    )
    url = f"postgresql://stewart@127.0.0.1:{port}/postgres"
    try:
        _wait_until_accepting(url, server)
        yield url
    finally:
        server.send_signal(signal.SIGINT)  # fast shutdown: SIGTERM would wait for pooled connections
        server.wait(timeout=30)
        shutil.rmtree(root, ignore_errors=True)


def _wait_until_accepting(url: str, server: subprocess.Popen, timeout_s: float = 30.0) -> None:
    deadline = time.monotonic() + timeout_s
    while True:
        if server.poll() is not None:
            raise RuntimeError(f"the test PostgreSQL server exited with status {server.returncode}")
        try:
            psycopg.connect(url).close()
            return
        except psycopg.OperationalError:
            if time.monotonic() > deadline:
                raise
            time.sleep(0.2)
