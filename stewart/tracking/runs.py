"""A run context that always ends FINISHED, FAILED or KILLED, and reopening a run to resume it."""

from __future__ import annotations

import time
from collections.abc import Callable, Iterator, Mapping
from contextlib import contextmanager

import mlflow

from stewart.core.errors import stopped
from stewart.tracking.heartbeat import PROCESS_TAG, Process, heartbeat, last_heartbeat, stale
from stewart.tracking.spec import LoggerSpec
from stewart.tracking.store import experiment_id, get_run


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
    on_start: Callable[[str], None] | None = None,
) -> Iterator[mlflow.ActiveRun]:
    """Start (or, with `run_id`, reopen) a run; it ends FINISHED, FAILED on an exception, KILLED on Ctrl-C.

    Ctrl-C arrives as KeyboardInterrupt (or, from inside Lightning, SystemExit): any non-Exception counts as killed,
    and a KeyboardInterrupt leaves as :class:`~stewart.core.errors.Stopped` naming the run, for the command to say
    how to resume it. While open, the run names its process and beats its heartbeat (see :func:`stale`).
    `on_start` is given the run's id as soon as it is open (a sweep's trial notes its run so).
    """
    experiment = experiment_id(spec)
    if run_id is not None:
        reopen(spec, run_id)
    # a reopened run keeps its name; a new one is named here, or MLflow draws one from Python's seeded `random`
    name = None if run_id else run_name
    with mlflow.start_run(run_id=run_id, experiment_id=None if run_id else experiment, run_name=name) as run:
        if params:
            mlflow.log_params(dict(params))
        mlflow.set_tags({**(tags or {}), PROCESS_TAG: Process.current().tag()})
        if on_start is not None:
            on_start(run.info.run_id)
        try:
            with heartbeat(spec.uri, run.info.run_id):
                yield run
        except Exception:
            mlflow.end_run("FAILED")
            raise
        except KeyboardInterrupt as interrupt:
            mlflow.end_run("KILLED")
            raise stopped(interrupt, run.info.run_id) from interrupt
        except BaseException:
            mlflow.end_run("KILLED")
            raise
