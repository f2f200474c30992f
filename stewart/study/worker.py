"""A study's worker (:mod:`stewart.study.sweep` starts them): it claims the next queued trial, runs it as one
``train(cfg)`` and one MLflow child run under a heartbeat, and reports it to the study and its parent run."""

from __future__ import annotations

import gc
import logging
import threading
import time
from collections.abc import Callable, Iterator, Sequence
from contextlib import contextmanager

import mlflow
import numpy as np
import optuna
from optuna.trial import FrozenTrial, TrialState

from stewart.study.parent import StudyTable, update_parent
from stewart.study.prepare import on_dead_worker, study_logger, study_sampler
from stewart.study.spec import (
    PARENT_RUN_ATTR,
    SweepSpec,
)
from stewart.study.storage import TRIAL_HEARTBEAT_S, open_storage
from stewart.training.interrupts import terminate_as_interrupt

log = logging.getLogger(__name__)

IDLE_POLL_S = 1.0  # s; a worker with nothing queued looks again this often: a cheap query, and it leaves
# within a second of the study's last trial (a heartbeat, 60 s, would keep it a minute)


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

    rdb = open_storage(storage, heartbeat_s, on_dead_worker(spec, extra))
    study = optuna.load_study(study_name=spec.study, storage=rdb)
    # a sampler seeded alike in every worker, or again on resume, would draw the same trials as another:
    # each worker's seed comes from (trials so far, its number), a pair no other worker on this host shares
    started = len(study.get_trials(deepcopy=False))
    study.sampler = study_sampler(spec, seed=int(np.random.SeedSequence([started, worker]).generate_state(1)[0]))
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
