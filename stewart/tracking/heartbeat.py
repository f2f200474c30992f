"""Stale runs: every open run names its process and beats a heartbeat tag.

A process killed with SIGKILL (or a host that dies) cannot end its run, which would stay
RUNNING forever. A RUNNING run is *stale* when its process is gone (same host) or its
heartbeat is older than a grace period (any host).
"""

from __future__ import annotations

import logging
import os
import platform as host
import threading
import time
from collections.abc import Iterator
from contextlib import contextmanager
from dataclasses import dataclass

import mlflow
import psutil
from mlflow.entities import Run
from mlflow.exceptions import MlflowException

from stewart.tracking.spec import LoggerSpec
from stewart.tracking.store import experiment_id

log = logging.getLogger(__name__)
PROCESS_TAG = "stewart.process"  # "<host>/<pid>/<process start time>" of the process that has the run open


HEARTBEAT_TAG = "stewart.heartbeat"  # unix seconds of the open run's last heartbeat


RUN_HEARTBEAT_S = 60.0  # how often an open run beats


STALE_AFTER_S = 900.0  # a silent RUNNING run on another host counts as gone after this (≫ RUN_HEARTBEAT_S)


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
        [experiment_id(spec)], "attributes.status = 'RUNNING'", order_by=["attributes.start_time ASC"]
    )
    now = time.time()
    return [run for run in running if stale(run, grace_s, now)]


@contextmanager
def heartbeat(uri: str, run_id: str, every_s: float = RUN_HEARTBEAT_S) -> Iterator[None]:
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
