"""Running a study (how, in :mod:`stewart.study`): its preparation, its parent run and queue, and the workers, each
trial one ``train(cfg)`` and one MLflow child run.
"""

from __future__ import annotations

import logging
import multiprocessing
import sys
import time
import warnings
from collections.abc import Sequence
from multiprocessing.context import BaseContext
from multiprocessing.process import BaseProcess
from typing import Any

import mlflow
import optuna
from optuna.trial import TrialState

from stewart.core.errors import stopped
from stewart.core.provenance import usable_cores
from stewart.study.parent import StudyTable, update_parent
from stewart.study.prepare import point_key, prepare, study_logger
from stewart.study.spec import (
    DEFAULT_STORAGE,
    PARENT_RUN_ATTR,
    SweepSpec,
)
from stewart.study.storage import TRIAL_HEARTBEAT_S, open_storage
from stewart.study.worker import work
from stewart.tracking.heartbeat import heartbeat
from stewart.training.interrupts import terminate_as_interrupt

log = logging.getLogger(__name__)

# What a worker runs, loaded once in multiprocessing's fork server: each worker is a fork of that server, started
# in milliseconds instead of the seconds a spawned interpreter spends importing torch, Lightning and MLflow
# again. The server only imports, so no worker inherits a thread, a connection or a store from it.
WORKER_PRELOAD = ["stewart.study.trial", "mlflow.store.tracking.sqlalchemy_store"]

STOP_GRACE_S = 10.0  # s; a worker that took the signal itself ends its trial within a training step or so

# Heartbeats and stale-trial recovery are marked experimental in Optuna; the sweep relies on them knowingly.
warnings.filterwarnings("ignore", category=optuna.exceptions.ExperimentalWarning)


def run_sweep(
    spec: SweepSpec,
    storage: str = DEFAULT_STORAGE,
    workers: int = 1,
    extra: Sequence[str] = (),
    heartbeat_s: int = TRIAL_HEARTBEAT_S,
    max_trials: int | None = None,
    table: StudyTable | None = None,
) -> optuna.Study:
    """Prepare the study, run `workers` processes on it (at most `max_trials` trials in all, if given), end its
    parent run as :func:`close_parent` says; return the study. The parent run holds the study, `table` its
    comparison table (:mod:`stewart.study.parent`), brought up to date as each trial ends and once more at the end.

    The parent run is RUNNING while they work: a resumed sweep reopens it, as resuming a training reopens its run.
    """
    study = prepare(spec, storage, extra, heartbeat_s)
    logger = study_logger(spec, extra)
    parent = str(study.user_attrs[PARENT_RUN_ATTR])
    client = mlflow.MlflowClient(logger.uri)
    if client.get_run(parent).info.status != "RUNNING":
        client.update_run(parent, status="RUNNING")
    failed_before = failed_trials(spec, storage)
    crashed = interrupted = False
    try:
        with heartbeat(logger.uri, parent):
            _run_workers(spec, storage, workers, extra, heartbeat_s, max_trials, table)
    except Exception:
        crashed = True
        raise
    except BaseException:  # Ctrl-C or SIGTERM (SystemExit, from inside Lightning)
        interrupted = True
        raise
    finally:
        study = optuna.load_study(study_name=spec.study, storage=open_storage(storage))
        update_parent(study, client, parent, table)
        failed = crashed or failed_trials(spec, storage) > failed_before
        status = close_parent(study, spec, interrupted=interrupted, failed=failed)
        if status is not None:
            client.set_terminated(parent, status)
    return study


def close_parent(study: optuna.Study, spec: SweepSpec, interrupted: bool, failed: bool) -> str | None:
    """The status a host's sweep ends its study's parent run with as its workers stop: FINISHED once the sweep is
    done; None (it stays RUNNING, for the host that runs it to end) while another host's trial runs; KILLED if
    stopped before it was done (Ctrl-C, SIGTERM, ``--trials``: a rerun does the rest); FAILED if a trial failed.
    """
    if done(study, spec):
        return "FINISHED"
    if study.get_trials(deepcopy=False, states=(TrialState.RUNNING,)):
        return None
    return "FAILED" if failed and not interrupted else "KILLED"


def _run_workers(
    spec: SweepSpec,
    storage: str,
    workers: int,
    extra: Sequence[str],
    heartbeat_s: int,
    max_trials: int | None,
    table: StudyTable | None,
) -> None:
    """:func:`work` here, or in `workers` processes that share the cores; Ctrl-C or SIGTERM is passed on to each."""
    if workers == 1:
        work(spec, storage, extra, heartbeat_s=heartbeat_s, max_trials=max_trials, table=table)
        return
    threads = max(1, usable_cores() // workers)
    context = _worker_context()
    # with a cap, worker k takes every workers-th of the trials: a share of 0 starts no process
    shares = [None if max_trials is None else len(range(k, max_trials, workers)) for k in range(workers)]
    processes = [
        context.Process(target=_worker, args=(spec, storage, list(extra), threads, k, heartbeat_s, share, table))
        for k, share in enumerate(shares)
        if share != 0
    ]
    for process in processes:
        process.start()
    try:
        with terminate_as_interrupt():
            for process in processes:
                process.join()
    except KeyboardInterrupt:  # Ctrl-C or SIGTERM here: each worker ends its trial, then the host stops
        _stop(processes)
        raise


def _worker(*args: Any) -> None:
    """A worker process: :func:`work`, ending on Ctrl-C or SIGTERM with the exit status a shell expects (130, 143)
    and no traceback; the host's command says how to go on, once, for all of its workers."""
    try:
        work(*args)
    except KeyboardInterrupt as interrupt:
        sys.exit(stopped(interrupt).exit_status)


def _stop(processes: Sequence[BaseProcess]) -> None:
    """Stop the workers once this process took Ctrl-C or SIGTERM. A terminal's Ctrl-C and a scheduler's SIGTERM
    reach the workers too, and a second signal would stop a worker at once, in the middle of a write to the store:
    so a worker is sent SIGTERM only if it is still running :data:`STOP_GRACE_S` later (the signal was this
    process's alone: ``kill <pid>``)."""
    deadline = time.monotonic() + STOP_GRACE_S
    for process in processes:
        process.join(max(0.0, deadline - time.monotonic()))
    for process in processes:
        if process.is_alive():
            process.terminate()
    for process in processes:
        process.join()


def _worker_context() -> BaseContext:
    """Where workers start: forks of a fork server with :data:`WORKER_PRELOAD` loaded; spawned interpreters where
    the platform has no fork server (Windows)."""
    if "forkserver" not in multiprocessing.get_all_start_methods():
        return multiprocessing.get_context("spawn")
    context = multiprocessing.get_context("forkserver")
    context.set_forkserver_preload(WORKER_PRELOAD)
    return context


def failed_trials(spec: SweepSpec, storage: str) -> int:
    """How many of the study's trials have failed so far (none before the study exists)."""
    try:
        study = optuna.load_study(study_name=spec.study, storage=storage)
    except KeyError:
        return 0
    return len(study.get_trials(deepcopy=False, states=(TrialState.FAIL,)))


def done(study: optuna.Study, spec: SweepSpec) -> bool:
    """Whether the sweep is over: every grid point has a finished trial, or a TPE study has `n_trials`.

    A failed trial whose point ran again does not count against it.
    """
    finished = study.get_trials(deepcopy=False, states=(TrialState.COMPLETE, TrialState.PRUNED))
    if spec.sampler == "tpe":
        return len(finished) >= spec.n_trials
    return {point_key(point) for point in spec.grid()} <= {point_key(t.params) for t in finished}
