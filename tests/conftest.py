"""Shared fixtures: the paper's configuration, seeded randomness, an independent IK to check against, a blank
MLflow store to start test stores from, a PostgreSQL server of the tests' own, and the fork server that the
tests' racing and faulting processes start from."""

import glob
import multiprocessing
import os
import pwd
import shutil
import signal
import socket
import subprocess
import sys
import tempfile
import time
from collections.abc import Callable, Iterator
from multiprocessing.context import BaseContext
from pathlib import Path

import mlflow
import numpy as np
import pandas as pd
import psycopg
import pytest
import torch
from hydra.core.global_hydra import GlobalHydra
from lightning.pytorch.callbacks import Callback
from mlflow.entities import Metric, Param

from stewart.config.compose import compose
from stewart.config.schemas import RunSpec
from stewart.core import channels
from stewart.core.channels import TARGET_NAMES
from stewart.core.kinematics import NR_TOL, PlatformSpec
from stewart.core.metrics import EvalSpec
from stewart.core.trajectories import TrajectorySpec, draw
from stewart.data.loaders import TrajectoryDataModule
from stewart.data.samples import samples
from stewart.deploy import leg_log
from stewart.study.sweep import WORKER_PRELOAD
from stewart.tracking.spec import LoggerSpec
from stewart.training.train import build
from tests.stores import changed, snapshot, user_stores

PAPER = RunSpec.from_config(compose())  # the composed defaults: the paper's configuration, from conf/

# What the tests' racing and faulting processes import, loaded once in multiprocessing's fork server: each such
# process is a fork of that server (a process of its own, racing on a real store or taking a real signal),
# started in milliseconds instead of the seconds a fresh interpreter takes to import MLflow, Optuna, torch and
# Lightning again. The server only imports, so no process inherits a store, a connection or a thread from another.
# A process's target lives in a test module, which imports this one: the server has it loaded too.
FORK_SERVER_PRELOAD = [*WORKER_PRELOAD, "stewart.study.sweep", "stewart.tracking.datasets", "stewart.deploy.registry",
                       "stewart.commands.train", "stewart.commands.sweep", "tests.conftest"]  # fmt: skip


def takes_ctrl_c() -> None:
    """A fresh interpreter's ``preexec_fn``: Ctrl-C taken as a terminal gives it, even where the tests run in the
    background, which leaves SIGINT ignored in every process they start (and Python keeps an ignored SIGINT
    ignored)."""
    signal.signal(signal.SIGINT, signal.SIG_DFL)


def forked_context() -> BaseContext:
    """The multiprocessing context whose processes are forks of a fork server with :data:`FORK_SERVER_PRELOAD`
    loaded (one server a pytest process, whichever test starts it first)."""
    context = multiprocessing.get_context("forkserver")
    context.set_forkserver_preload(FORK_SERVER_PRELOAD)
    return context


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


@pytest.fixture(scope="session")
def blank_store(tmp_path_factory) -> Path:
    """An MLflow sqlite store with its tables and nothing in them. MLflow builds a new store's tables with its
    migrations, a second or two each time, so the tests' stores start as copies of this one (:func:`copy_of`)."""
    path = tmp_path_factory.mktemp("blank-store") / "mlflow.db"
    mlflow.MlflowClient(f"sqlite:///{path}").search_experiments(max_results=1)
    return path


def copy_of(blank: Path, path: Path) -> str:
    """`path` as a copy of the blank store (:func:`blank_store`), its folder made; its tracking URI."""
    path.parent.mkdir(parents=True, exist_ok=True)
    shutil.copyfile(blank, path)
    return f"sqlite:///{path}"


SMOKE_OVERRIDES = ["experiment=smoke", "data.cache_dir=null"]


ENCODER_OVERRIDES = [*SMOKE_OVERRIDES, "sensor=encoder", "sensor.window=9"]


def module(*overrides: str, base: tuple[str, ...] = tuple(ENCODER_OVERRIDES)) -> TrajectoryDataModule:
    spec = RunSpec.from_config(compose([*base, *overrides]))
    return TrajectoryDataModule(spec.platform, spec.trajectory, spec.data, spec.sensor, spec.seed)


NO_FIGURES = "eval.figures=false"  # a run's figures are half a smoke training's time: drawn where a test looks
# A suite family's validation and oracle parts (SG tuned on, FIR fitted on) at a size a test affords
SMALL_PARTS = ("suite.validation_trajectories=2", "suite.oracle_trajectories=3")


@pytest.fixture
def store(tmp_path, blank_store):
    """Overrides that send runs, artifacts and data caches to a temporary place, and draw no run figures."""
    return [
        f"logger.tracking_uri={copy_of(blank_store, tmp_path / 'mlflow.db')}",
        f"logger.artifact_location={tmp_path / 'artifacts'}",
        f"data.cache_dir={tmp_path / 'cache'}",
        NO_FIGURES,
    ]


def smoke(store, *extra):
    return compose(["experiment=smoke", *store, *extra])


def logged_runs(cfg):
    mlflow.set_tracking_uri(LoggerSpec.from_config(cfg.logger).uri)
    return mlflow.search_runs(experiment_names=["stewart"], order_by=["start_time ASC"])


@pytest.fixture
def live_store(tmp_path, blank_store):
    mlflow.set_tracking_uri(uri := copy_of(blank_store, tmp_path / "mlflow.db"))
    return [f"logger.tracking_uri={uri}", f"logger.artifact_location={tmp_path / 'a'}"]


class Record(Callback):
    """Gradient norms after clipping, and optionally an interruption at the start of an epoch."""

    def __init__(self, stop_at_epoch=None, error=KeyboardInterrupt):
        self.norms, self.stop_at_epoch, self.error = [], stop_at_epoch, error

    def on_before_zero_grad(self, trainer, pl_module, optimizer):
        grads = [p.grad.norm() for p in pl_module.parameters() if p.grad is not None]
        if grads:
            self.norms.append(float(torch.linalg.vector_norm(torch.stack(grads))))

    def on_train_epoch_start(self, trainer, pl_module):
        if trainer.current_epoch == self.stop_at_epoch:
            raise self.error("stopped by the test")


def untrained(*overrides):
    """An untrained smoke network (random weights, fitted normalisers)."""
    return build(RunSpec.from_config(compose(["experiment=smoke", "data.cache_dir=null", *overrides])))[1]


SMOKE_RUN = RunSpec.from_config(compose(["experiment=smoke", "data.cache_dir=null"]))


POSE_ATOL = 10 * NR_TOL  # NR stops within NR_TOL of the lengths; the pose follows to about that


@pytest.fixture(scope="module")
def motion():
    """One smoke trajectory's exact legs and pose, (T, 18) each, and its time step."""
    run = SMOKE_RUN
    params = draw(run.platform, run.trajectory, run.data.n_steps, run.data.dt, 5, np.arange(1)).parameters
    inputs, targets = samples(run.platform, run.trajectory, params, run.data.n_steps, run.data.dt)
    return inputs[0], targets[0], run.data.dt


def as_log(legs: np.ndarray, dt: float, rates: bool = True) -> pd.DataFrame:
    frame = pd.DataFrame(legs, columns=list(channels.INPUT_NAMES))
    frame.insert(0, "t", 10.0 + dt * np.arange(len(legs)))
    return frame if rates else frame[["t", *leg_log.LENGTHS]]


@pytest.fixture
def sweep_store(tmp_path, blank_store):
    """A store holding a parent and child runs as stewart-sweep leaves them, without training anything."""
    mlflow.set_tracking_uri(copy_of(blank_store, tmp_path / "mlflow.db"))
    experiment = mlflow.create_experiment("stewart", artifact_location=(tmp_path / "art").as_uri())
    client = mlflow.MlflowClient()
    figure = tmp_path / "figure.png"
    figure.write_bytes(b"\x89PNG fake")
    for study, cells in (("ablation_arch", [(1, 32), (3, 32)]), ("ablation_loss", [(3, 32)])):
        parent = client.create_run(experiment, tags={"study": study, "experiment_preset": "sweep"})
        client.set_terminated(parent.info.run_id)
        for layers, units in cells:
            for seed in (0, 1):
                for scheme in ("B",) if study == "ablation_arch" else ("A", "B"):
                    run = client.create_run(
                        experiment,
                        tags={"study": study, "experiment_preset": "paper", "mlflow.parentRunId": parent.info.run_id},
                    )
                    rid = run.info.run_id
                    weights = compose([f"loss={scheme}"]).loss
                    params = {"model.num_layers": layers, "model.hidden_size": units, "seed": seed}
                    params |= {f"loss.{key}": value for key, value in weights.items()}
                    scale = layers * (1 + seed)
                    metrics = {
                        "val/best_loss": 1e-3 * scale,
                        "test/mse/pose": 1e-5 * scale,
                        "test/mse/velocity": 2e-5 * scale,
                        "test/mse/acceleration": 3e-5 * scale,
                        "test/median_epoch_time_s": 0.4,
                        **{f"test/rmse/{c}": 0.001 for c in (*TARGET_NAMES, "position")},
                        **{f"test/max_error/{c}": 0.002 for c in (*TARGET_NAMES, "position")},
                    }
                    now = int(time.time() * 1000)
                    history = [
                        Metric(key, value, now, 20 * step)
                        for step in range(3)
                        for key, value in (("val/loss", 1e-2 / (step + 1)), ("epoch", 6 * step))
                    ]
                    final = [Metric(key, value, now, 0) for key, value in metrics.items()]
                    given = [Param(key, str(value)) for key, value in params.items()]
                    client.log_batch(rid, metrics=history + final, params=given)  # one transaction a run
                    for name in ("loss_curve.png", "pose.png", "velocity_acceleration.png"):
                        client.log_artifact(rid, str(figure))
                        client.log_artifact(rid, str(renamed(figure, name)))
                    client.set_terminated(rid)
    return tmp_path


def renamed(path, name):
    target = path.with_name(name)
    target.write_bytes(path.read_bytes())
    return target


def run_command(main, monkeypatch, *argv: str) -> None:
    """Run a Hydra command's entry point in this process as ``<command> argv…``, leaving Hydra clear after."""
    monkeypatch.setattr(sys, "argv", ["stewart", *argv])
    try:
        main()
    finally:
        GlobalHydra.instance().clear()


_STORES = pytest.StashKey[tuple]()


def pytest_sessionstart(session: pytest.Session) -> None:
    """Note the checkout's own stores before the run (in the controller, not in each xdist worker), before any
    test points MLFLOW_TRACKING_URI elsewhere."""
    if not hasattr(session.config, "workerinput"):
        paths = user_stores()
        session.config.stash[_STORES] = (paths, snapshot(paths))


def pytest_sessionfinish(session: pytest.Session, exitstatus: int) -> None:
    """Fail the run if a test wrote into, created or removed one of the checkout's own stores."""
    if hasattr(session.config, "workerinput") or _STORES not in session.config.stash:
        return
    paths, before = session.config.stash[_STORES]
    touched = changed(before, snapshot(paths))
    if touched:
        session.exitstatus = pytest.ExitCode.TESTS_FAILED
        reporter = session.config.pluginmanager.get_plugin("terminalreporter")
        message = (
            f"the tests changed the checkout's own stores: {', '.join(touched)} (give each test a store of its own)"
        )
        if reporter:
            reporter.ensure_newline()
            reporter.write_line(message, red=True)
        else:
            print(message, file=sys.stderr)
