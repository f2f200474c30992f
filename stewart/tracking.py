"""MLflow: where runs are stored, a run context that always ends FINISHED, FAILED or KILLED, and stale runs.

The default store is ``sqlite:///<project>/mlflow.db`` with artifacts under
``<project>/mlartifacts`` (MLflow 3 refuses the plain file store). The
``logger`` config group, or ``MLFLOW_TRACKING_URI``, points elsewhere.

A process killed with SIGKILL (or a host that dies) cannot end its run, which
would stay RUNNING forever. So every open run names its process (a tag) and
beats a heartbeat tag; a RUNNING run is *stale* when its process is gone (same
host) or its heartbeat is older than a grace period (any host).
"""

from __future__ import annotations

import logging
import os
import platform as host
import threading
import time
from collections.abc import Iterator, Mapping
from contextlib import contextmanager
from dataclasses import dataclass
from pathlib import Path
from typing import Any, ClassVar

import mlflow
import psutil
import torch
from mlflow.entities import Run
from mlflow.exceptions import MlflowException
from omegaconf import DictConfig, OmegaConf

from stewart.config import PROJECT_ROOT, Spec
from stewart.provenance import git_state

log = logging.getLogger(__name__)
# Config keys added after the first runs were logged, at the values that reproduce those runs: a stored
# config or checkpoint without them was trained this way (exact 18-channel inputs, zero initial state, …).
LEGACY_VALUES: dict[str, dict[str, Any]] = {
    "data": {"burn_in": 0, "inputs": "lengths_rates_accels"},
    "sensor": {"name": "ideal"},
    "trainer": {"max_steps": None, "accelerator": "cpu", "devices": "auto", "precision": None},
    "model": {"initial_state": "zero"},
}
# Without this tag the MLflow 3 UI opens an experiment in its GenAI view, which hides training runs' metrics.
UI_TAGS = {"mlflow.experimentKind": "custom_model_development"}
PROCESS_TAG = "stewart.process"  # "<host>/<pid>/<process start time>" of the process that has the run open
HEARTBEAT_TAG = "stewart.heartbeat"  # unix seconds of the open run's last heartbeat
HEARTBEAT_S = 60.0  # how often an open run beats
STALE_AFTER_S = 900.0  # a silent RUNNING run on another host counts as gone after this (≫ HEARTBEAT_S)


@dataclass
class LoggerSpec(Spec):
    """Where runs go (`logger` config group, conf/logger/mlflow.yaml); None picks the defaults below."""

    group: ClassVar[str] = "logger"

    tracking_uri: str | None
    artifact_location: str | None
    experiment_name: str

    @property
    def uri(self) -> str:
        """The tracking URI in force: the config key, then the environment, then the project's sqlite file."""
        return self.tracking_uri or os.environ.get("MLFLOW_TRACKING_URI") or f"sqlite:///{PROJECT_ROOT / 'mlflow.db'}"

    @property
    def artifacts(self) -> str:
        """Artifact root URI for experiments this creates."""
        return Path(self.artifact_location or PROJECT_ROOT / "mlartifacts").resolve().as_uri()

    def experiment_id(self) -> str:
        """The id of the experiment, created with the artifact root if it does not exist yet."""
        mlflow.set_tracking_uri(self.uri)
        found = mlflow.get_experiment_by_name(self.experiment_name)
        if found is not None:
            return found.experiment_id
        try:
            return mlflow.create_experiment(self.experiment_name, artifact_location=self.artifacts, tags=UI_TAGS)
        except MlflowException:  # created meanwhile by another worker
            return mlflow.get_experiment_by_name(self.experiment_name).experiment_id


def flatten(cfg: Mapping[str, Any], prefix: str = "") -> dict[str, str]:
    """Nested config -> {"data.n_trajectories": "100", …}, every leaf as a string (MLflow params)."""
    flat: dict[str, str] = {}
    for key, value in cfg.items():
        name = f"{prefix}{key}"
        if isinstance(value, Mapping):
            flat |= flatten(value, f"{name}.")
        else:
            flat[name] = str(value)
    return flat


def run_tags(preset: str) -> dict[str, str]:
    """Provenance tags every run carries."""
    state = git_state()
    return {
        "git_commit": state.commit,
        "git_dirty": str(state.dirty),
        "experiment_preset": preset,
        "host": host.node(),
        "torch_version": torch.__version__,
    }


@dataclass(frozen=True)
class Process:
    """An operating-system process, told apart from a later one that reuses its pid by its start time."""

    host: str
    pid: int
    started: float  # seconds since the epoch, as psutil reports it

    @classmethod
    def current(cls) -> Process:
        return cls(host.node(), os.getpid(), psutil.Process().create_time())

    @classmethod
    def parse(cls, tag: str | None) -> Process | None:
        """The process a PROCESS_TAG names; None for a missing or foreign tag."""
        try:
            name, pid, started = (tag or "").rsplit("/", 2)
            return cls(name, int(pid), float(started))
        except ValueError:
            return None

    def tag(self) -> str:
        return f"{self.host}/{self.pid}/{self.started:.3f}"

    def alive(self) -> bool | None:
        """Whether the process still runs; None when it ran on another host, where this cannot tell."""
        if self.host != host.node():
            return None
        try:
            return abs(psutil.Process(self.pid).create_time() - self.started) < 1e-2
        except psutil.Error:  # no such process, or a zombie
            return False


def stale(run: Run, grace_s: float = STALE_AFTER_S, now: float | None = None) -> bool:
    """Whether `run` says RUNNING but nothing runs it: its process is gone (this host), or it has been silent
    for more than `grace_s` seconds (another host, or a run from before heartbeats)."""
    if run.info.status != "RUNNING":
        return False
    alive = (process := Process.parse(run.data.tags.get(PROCESS_TAG))) and process.alive()
    if alive is not None:
        return not alive
    return (time.time() if now is None else now) - last_heartbeat(run) > grace_s


def last_heartbeat(run: Run) -> float:
    """Unix seconds of the run's last heartbeat, or of its start if it never beat."""
    return float(run.data.tags.get(HEARTBEAT_TAG, run.info.start_time / 1000))


def stale_runs(spec: LoggerSpec, grace_s: float = STALE_AFTER_S) -> list[Run]:
    """The stale runs of the logger's experiment, oldest first."""
    client = mlflow.MlflowClient(spec.uri)
    running = client.search_runs(
        [spec.experiment_id()], "attributes.status = 'RUNNING'", order_by=["attributes.start_time ASC"]
    )
    now = time.time()
    return [run for run in running if stale(run, grace_s, now)]


@contextmanager
def heartbeat(uri: str, run_id: str, every_s: float = HEARTBEAT_S) -> Iterator[None]:
    """Beat run `run_id`'s heartbeat tag every `every_s` seconds, from a thread, while the block runs."""
    client = mlflow.MlflowClient(uri)
    done = threading.Event()

    def beat() -> None:
        while True:
            try:
                client.set_tag(run_id, HEARTBEAT_TAG, f"{time.time():.3f}")
            except MlflowException as error:  # a busy store: the next beat tries again, the run goes on
                log.warning("heartbeat of run %s not recorded: %s", run_id, error)
            if done.wait(every_s):
                return

    thread = threading.Thread(target=beat, name=f"heartbeat-{run_id}", daemon=True)
    thread.start()
    try:
        yield
    finally:
        done.set()
        thread.join()


def reopen(spec: LoggerSpec, run_id: str) -> None:
    """Make run `run_id` ready to be reopened: a clear error if a live process still has it open; a stale run
    is ended KILLED first, so that it says so even if reopening fails before the run starts again."""
    run = get_run(spec, run_id)
    if run.info.status != "RUNNING":
        return
    process = Process.parse(run.data.tags.get(PROCESS_TAG))
    if process is not None and process.alive():
        raise ValueError(f"run {run_id} is still running, in process {process.pid} on {process.host}: stop it first")
    if not stale(run):
        raise ValueError(
            f"run {run_id} is RUNNING on {process.host if process else 'another host'} and beat"
            f" {time.time() - last_heartbeat(run):.0f} s ago; if its process is gone, end it with"
            f" `stewart-runs --stale --kill --grace 0` first"
        )
    mlflow.MlflowClient(spec.uri).set_terminated(run_id, "KILLED")


@contextmanager
def tracked_run(
    spec: LoggerSpec,
    run_name: str | None = None,
    params: Mapping[str, str] | None = None,
    tags: Mapping[str, str] | None = None,
    run_id: str | None = None,
) -> Iterator[mlflow.ActiveRun]:
    """Start (or, with `run_id`, reopen) a run; it ends FINISHED, FAILED on an exception, KILLED on Ctrl-C.

    Ctrl-C arrives as KeyboardInterrupt (or, from inside Lightning, SystemExit): any non-Exception counts as killed.
    While open, the run names its process and beats its heartbeat (see :func:`stale`).
    """
    experiment = spec.experiment_id()
    if run_id is not None:
        reopen(spec, run_id)
    with mlflow.start_run(run_id=run_id, experiment_id=None if run_id else experiment, run_name=run_name) as run:
        if params:
            mlflow.log_params(dict(params))
        mlflow.set_tags({**(tags or {}), PROCESS_TAG: Process.current().tag()})
        try:
            with heartbeat(spec.uri, run.info.run_id):
                yield run
        except Exception:
            mlflow.end_run("FAILED")
            raise
        except BaseException:
            mlflow.end_run("KILLED")
            raise


def get_run(spec: LoggerSpec, run_id: str) -> Run:
    """The run `run_id`; a clear error if this store has none."""
    mlflow.set_tracking_uri(spec.uri)
    try:
        return mlflow.get_run(run_id)
    except MlflowException as error:
        raise LookupError(f"no MLflow run {run_id!r} in {spec.uri}") from error


def source_run(spec: LoggerSpec, reference: str) -> str:
    """The run id behind `reference`: a run id as it is, or the source run of a registered model version,
    ``models:/<name>@<alias>`` or ``models:/<name>/<version>``; a clear error if the registry has none."""
    if not reference.startswith("models:/"):
        return reference
    name, by_alias, alias = reference.removeprefix("models:/").partition("@")
    client = mlflow.MlflowClient(spec.uri)
    try:
        if by_alias:
            version = client.get_model_version_by_alias(name, alias)
        else:
            name, _, number = name.partition("/")
            version = client.get_model_version(name, number)
    except MlflowException as error:
        raise LookupError(f"no registered model {reference} in {spec.uri}") from error
    return str(version.run_id)


def stored_config(spec: LoggerSpec, run_id: str) -> DictConfig:
    """The resolved ``config.yaml`` logged with run `run_id`; keys it predates at their LEGACY_VALUES."""
    get_run(spec, run_id)
    cfg = OmegaConf.create(mlflow.artifacts.load_text(f"runs:/{run_id}/config.yaml"))
    if not isinstance(cfg, DictConfig):
        raise ValueError(f"run {run_id} has no config mapping in config.yaml")
    return OmegaConf.merge(OmegaConf.create(LEGACY_VALUES), cfg)
