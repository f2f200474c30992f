"""Running a study (how, in :mod:`stewart.study`): its preparation, its parent run and queue, and the workers, each
trial one ``train(cfg)`` and one MLflow child run.
"""

from __future__ import annotations

import gc
import json
import logging
import multiprocessing
import sys
import threading
import time
import warnings
from collections.abc import Callable, Iterator, Mapping, Sequence
from contextlib import contextmanager
from dataclasses import asdict
from multiprocessing.context import BaseContext
from multiprocessing.process import BaseProcess
from typing import Any

import mlflow
import numpy as np
import optuna
from mlflow.entities import Param
from optuna.trial import FrozenTrial, TrialState

from stewart.config.compose import compose
from stewart.core.errors import stopped
from stewart.core.provenance import usable_cores
from stewart.study.parent import StudyTable, record, space_params
from stewart.study.spec import (
    DEFAULT_STORAGE,
    PARENT_RUN_ATTR,
    SweepSpec,
    distributions,
    first_point,
    overrides_of,
)
from stewart.study.storage import TRIAL_HEARTBEAT_S, open_storage
from stewart.tracking.heartbeat import heartbeat
from stewart.tracking.spec import LoggerSpec
from stewart.tracking.store import database_lock, experiment_id, run_tags
from stewart.training.interrupts import terminate_as_interrupt

log = logging.getLogger(__name__)

# What a worker runs, loaded once in multiprocessing's fork server: each worker is a fork of that server, started
# in milliseconds instead of the seconds a spawned interpreter spends importing torch, Lightning and MLflow
# again. The server only imports, so no worker inherits a thread, a connection or a store from it.
WORKER_PRELOAD = ["stewart.study.trial", "mlflow.store.tracking.sqlalchemy_store"]

STOP_GRACE_S = 10.0  # s; a worker that took the signal itself ends its trial within a training step or so

IDLE_POLL_S = 1.0  # s; a worker with nothing queued looks again this often: a cheap query, and it leaves
# within a second of the study's last trial (a heartbeat, 60 s, would keep it a minute)


# Heartbeats and stale-trial recovery are marked experimental in Optuna; the sweep relies on them knowingly.
warnings.filterwarnings("ignore", category=optuna.exceptions.ExperimentalWarning)


def check_space(study: optuna.Study, spec: SweepSpec) -> None:
    """ValueError if the study's trials drew a parameter from another space than the sweep file's now.

    Optuna fixes each parameter's distribution with the first trial, so a study
    cannot take, say, an extra seed: every new trial would fail.
    """
    expected = distributions(spec)
    for trial in study.get_trials(deepcopy=False):
        for key, dist in trial.distributions.items():
            if key in expected and dist != expected[key]:
                raise ValueError(
                    f"study {spec.study!r} drew {key!r} from {dist}, but the sweep file now says {expected[key]}:"
                    " a study's space is fixed by its first trial. Give the sweep a new study name, or delete the"
                    f" study (optuna delete-study --study-name {spec.study} --storage URL) to start it afresh."
                )


def prepare(spec: SweepSpec, storage: str, extra: Sequence[str], heartbeat_s: int = TRIAL_HEARTBEAT_S) -> optuna.Study:
    """Create or load the study once (before any worker starts), its MLflow parent run, and its queue.

    A trial's config is composed first, so a bad override or space key stops the sweep before it writes anything.
    """
    logger = study_logger(spec, extra)
    rdb = open_storage(storage, heartbeat_s, _on_dead_worker(spec, extra))
    with database_lock(storage, f"prepare-{spec.study}"):  # hosts starting at once: one parent, each point once
        return _prepare(spec, rdb, logger)


def study_logger(spec: SweepSpec, extra: Sequence[str]) -> LoggerSpec:
    """The store of the study's runs, parent and trials alike: the logger of a trial's config (the sweep file's
    overrides, then the command line's), worked out here alone."""
    return LoggerSpec.from_config(compose(overrides_of(spec, first_point(spec), extra)).logger)


def _prepare(spec: SweepSpec, rdb: optuna.storages.RDBStorage, logger: LoggerSpec) -> optuna.Study:
    pruner = optuna.pruners.MedianPruner(n_warmup_steps=2) if spec.pruning else optuna.pruners.NopPruner()
    study = optuna.create_study(
        study_name=spec.study,
        storage=rdb,
        sampler=_sampler(spec),
        pruner=pruner,
        direction=spec.direction,
        load_if_exists=True,
    )
    check_space(study, spec)
    if study.metric_names != [spec.metric]:
        study.set_metric_names([spec.metric])  # optuna-dashboard shows it instead of "Objective 0"
    if PARENT_RUN_ATTR not in study.user_attrs:
        experiment = experiment_id(logger)  # the store built first, under its lock
        client = mlflow.MlflowClient(logger.uri)
        parent = client.create_run(experiment, run_name=spec.study, tags={"study": spec.study, **run_tags("sweep")})
        client.log_text(parent.info.run_id, json.dumps(asdict(spec), indent=2), "sweep.json")
        client.log_batch(parent.info.run_id, params=[Param(k, v) for k, v in space_params(spec).items()])
        study.set_user_attr(PARENT_RUN_ATTR, parent.info.run_id)
    if spec.sampler == "grid":
        optuna.storages.fail_stale_trials(study)
        _queue_pending_points(study, spec)
    return study


def _on_dead_worker(spec: SweepSpec, extra: Sequence[str]) -> Callable[[optuna.Study, FrozenTrial], None]:
    """The callback for a trial failed for its stale heartbeat: its MLflow run, left RUNNING, ends KILLED, and
    a grid point is queued again (a TPE study asks for a new trial anyway)."""

    def end_run(study: optuna.Study, trial: FrozenTrial) -> None:
        log.warning("[%s] trial %d: its worker died, the trial is FAIL", study.study_name, trial.number)
        logger = study_logger(spec, extra)
        client = mlflow.MlflowClient(logger.uri)
        query = f"tags.study = '{spec.study}' AND tags.trial = '{trial.number}' AND attributes.status = 'RUNNING'"
        for run in client.search_runs([experiment_id(logger)], query):
            client.set_terminated(run.info.run_id, "KILLED")
        if spec.sampler == "grid":
            study.enqueue_trial(trial.params or trial.system_attrs["fixed_params"])

    return end_run


def _queue_pending_points(study: optuna.Study, spec: SweepSpec) -> None:
    """Queue each grid point that no trial has completed, is running or is waiting for."""
    keep = (TrialState.COMPLETE, TrialState.PRUNED, TrialState.WAITING, TrialState.RUNNING)
    taken = {_key(t.params or t.system_attrs.get("fixed_params", {})) for t in study.get_trials(states=keep)}
    for point in spec.grid():
        if _key(point) not in taken:
            study.enqueue_trial(point)


def _key(params: Mapping[str, Any]) -> str:
    return json.dumps(dict(params), sort_keys=True, default=str)


def work(
    spec: SweepSpec,
    storage: str,
    extra: Sequence[str],
    threads: int | None = None,
    worker: int = 0,
    heartbeat_s: int = TRIAL_HEARTBEAT_S,
    max_trials: int | None = None,
    table: StudyTable | None = None,
) -> None:
    """One worker (number `worker` on this host): claim queued trials (grid) or ask new ones (TPE) until the
    study is done, or `max_trials` have run; a grid worker whose queue runs dry takes over dead workers' points.
    After each trial the study's parent run is brought up to date (:func:`stewart.study.parent.record`, with
    `table`). SIGTERM stops it as Ctrl-C does: its trial fails, its run ends KILLED, and the point runs again on
    resume."""
    with terminate_as_interrupt():
        _work(spec, storage, extra, threads, worker, heartbeat_s, max_trials, table)


def _work(
    spec: SweepSpec,
    storage: str,
    extra: Sequence[str],
    threads: int | None,
    worker: int,
    heartbeat_s: int,
    max_trials: int | None,
    table: StudyTable | None,
) -> None:
    from stewart.study.trial import objective  # the trainer loads in a worker; preparing a study needs none

    rdb = open_storage(storage, heartbeat_s, _on_dead_worker(spec, extra))
    study = optuna.load_study(study_name=spec.study, storage=rdb)
    # a sampler seeded alike in every worker, or again on resume, would draw the same trials as another:
    # each worker's seed comes from (trials so far, its number), a pair no other worker on this host shares
    started = len(study.get_trials(deepcopy=False))
    study.sampler = _sampler(spec, seed=int(np.random.SeedSequence([started, worker]).generate_state(1)[0]))
    parent = str(study.user_attrs[PARENT_RUN_ATTR])
    report = _reporter(mlflow.MlflowClient(study_logger(spec, extra).uri), parent, table)
    extra = [*extra, f"trainer.threads={threads}"] if threads else list(extra)
    if spec.sampler == "tpe":
        finished = (TrialState.COMPLETE, TrialState.PRUNED)
        remaining = spec.n_trials - len(study.get_trials(deepcopy=False, states=finished))
        remaining = remaining if max_trials is None else min(remaining, max_trials)
        if remaining > 0:  # at most that many attempts, so repeated failures cannot loop forever
            study.optimize(
                lambda t: objective(t, spec, extra, parent),
                n_trials=remaining,
                callbacks=[optuna.study.MaxTrialsCallback(spec.n_trials, states=finished), report],
                catch=(Exception,),
                gc_after_trial=True,
            )
        return
    ran = 0
    while (max_trials is None or ran < max_trials) and (trial := _next_trial(study, rdb)) is not None:
        ran += 1
        with _heartbeat(rdb, trial._trial_id):
            try:
                value = objective(trial, spec, extra, parent)
            except optuna.TrialPruned:
                frozen = study.tell(trial, state=TrialState.PRUNED)
            except Exception as error:
                log.error("trial %d failed: %s: %s", trial.number, type(error).__name__, error)
                frozen = study.tell(trial, state=TrialState.FAIL)
            except BaseException:  # Ctrl-C: the point runs again on resume
                study.tell(trial, state=TrialState.FAIL)
                raise
            else:
                frozen = study.tell(trial, value)
        report(study, frozen)
        gc.collect()  # a finished trial's trainer, model and data hold each other in cycles: free them now


def _next_trial(study: optuna.Study, storage: optuna.storages.RDBStorage) -> optuna.Trial | None:
    """The next queued trial; once the queue is empty, the point of a dead worker's trial, queued again.

    While other workers' trials run, this worker waits for them, looking every IDLE_POLL_S: each ends, or goes
    stale and is queued again, so no worker's death leaves its point undone while another worker lives.
    """
    said = 0
    while True:
        optuna.storages.fail_stale_trials(study)  # the storage's callback queues their points
        if (trial := _claim(study, storage)) is not None:
            return trial
        running = len(study.get_trials(deepcopy=False, states=(TrialState.RUNNING,)))
        if not running:
            return None
        if running != said:
            log.info("[%s] queue empty: waiting for %d running trial(s) of other workers", study.study_name, running)
            said = running
        time.sleep(IDLE_POLL_S)


def _claim(study: optuna.Study, storage: optuna.storages.RDBStorage) -> optuna.Trial | None:
    """Take one queued trial; the storage lets only one worker move it from WAITING to RUNNING.

    Its first heartbeat is recorded at once, so a worker that dies at any moment after leaves a trial that
    goes stale (one without a heartbeat never would, and the others would wait for it forever).
    """
    for waiting in study.get_trials(deepcopy=False, states=(TrialState.WAITING,)):
        # FrozenTrial keeps the storage's id private; study.ask() would create a trial when it loses a race
        if storage.set_trial_state_values(waiting._trial_id, TrialState.RUNNING):
            storage.record_heartbeat(waiting._trial_id)
            return optuna.Trial(study, waiting._trial_id)
    return None


@contextmanager
def _heartbeat(storage: optuna.storages.RDBStorage, trial_id: int) -> Iterator[None]:
    """Record the trial's heartbeat while it runs, so a host that dies leaves a trial others can reclaim (its
    first beat was recorded when it was claimed: :func:`_claim`)."""
    stop = threading.Event()

    def beat() -> None:
        while not stop.wait(storage.get_heartbeat_interval() or 60):
            storage.record_heartbeat(trial_id)

    thread = threading.Thread(target=beat, daemon=True)
    thread.start()
    try:
        yield
    finally:
        stop.set()
        thread.join()


def _reporter(
    client: mlflow.MlflowClient, parent: str, table: StudyTable | None
) -> Callable[[optuna.Study, FrozenTrial], None]:
    """What a worker does as a trial ends: one line, and the parent run brought up to date; a store that fails
    to take the update costs a warning, never the study."""

    def report(study: optuna.Study, trial: FrozenTrial) -> None:
        value = "" if trial.value is None else f" {trial.value:.6g}"
        print(f"[{study.study_name}] trial {trial.number} {trial.state.name}{value} {trial.params}", flush=True)
        update_parent(study, client, parent, table)

    return report


def update_parent(study: optuna.Study, client: mlflow.MlflowClient, parent: str, table: StudyTable | None) -> None:
    """:func:`stewart.study.parent.record`, a failure of it logged as a warning."""
    try:
        record(study, client, parent, table)
    except Exception as error:  # the parent's view of the study must never stop the study
        log.warning(
            "[%s] the parent run %s was not updated: %s: %s", study.study_name, parent, type(error).__name__, error
        )


def _sampler(spec: SweepSpec, seed: int = 0) -> optuna.samplers.BaseSampler:
    # grid trials come from the queue with fixed params; the sampler only matters for TPE
    if spec.sampler == "tpe":
        return optuna.samplers.TPESampler(seed=seed)
    return optuna.samplers.RandomSampler(seed=seed)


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
    return {_key(point) for point in spec.grid()} <= {_key(t.params) for t in finished}
