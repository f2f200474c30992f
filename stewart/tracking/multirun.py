"""Every ``stewart-train --multirun`` grouped under one parent run, on every launcher (basic, joblib, submitit):
the parent is named for the sweep's overrides and tagged with the multirun's folder; each job is its child,
tagged with its Hydra job number and overrides.

:class:`MultirunParent` (a Hydra callback, ``hydra.callbacks`` in conf/config.yaml) opens the parent as the
multirun starts and ends it FINISHED, FAILED or KILLED as its jobs did (a multirun stopped with Ctrl-C or SIGTERM
never reaches Hydra's end of it: its process ends the parent as it exits). A job, wherever it runs, finds its
parent by the folder (:func:`parent_run`: get-or-create under one lock, so that jobs starting at once on other
hosts make one parent); where it cannot (a lock that times out, a store that refuses), the job still runs,
ungrouped, and one line on stderr says why.
"""

from __future__ import annotations

import atexit
import math
import sys
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import mlflow
from filelock import Timeout
from hydra.experimental.callback import Callback
from omegaconf import DictConfig

from stewart.tracking.heartbeat import stale
from stewart.tracking.names import sweep_name
from stewart.tracking.spec import LoggerSpec
from stewart.tracking.store import database_lock, experiment_id, run_tags

FOLDER_TAG = "multirun"  # the multirun's folder (hydra.sweep.dir), on the parent and on each job
JOB_TAG = "multirun_job"  # a job's Hydra job number
OVERRIDES_TAG = "multirun_overrides"  # a job's own overrides
PARENT_PRESET = "multirun"  # the parent's experiment_preset tag: no training of its own
TRAINING_JOB = "train"  # hydra.job.name of stewart-train: the multiruns this groups


def parent_run(logger: LoggerSpec, folder: str, name: str) -> str:
    """The id of the parent run of the multirun in `folder`, made now (named `name`) if no job or callback made it
    yet; one process at a time, on any host sharing the store."""
    with database_lock(logger.uri, "multirun-parent"):
        experiment = experiment_id(logger)  # builds a fresh store under its own lock, before a client opens it
        client = mlflow.MlflowClient(logger.uri)
        query = f"tags.{FOLDER_TAG} = '{folder}' AND tags.experiment_preset = '{PARENT_PRESET}'"
        found = client.search_runs([experiment], query, max_results=1)
        if found:
            return found[0].info.run_id
        tags = {FOLDER_TAG: folder, **run_tags(PARENT_PRESET)}
        return client.create_run(experiment, run_name=name, tags=tags).info.run_id


def job_tags(logger: LoggerSpec, folder: str, job: int, overrides: Sequence[str]) -> dict[str, str]:
    """A multirun job's tags: its parent (made if need be), its number and its overrides; without the parent
    (one line on stderr naming why) where it cannot be found or made."""
    own = {FOLDER_TAG: folder, JOB_TAG: str(job), OVERRIDES_TAG: " ".join(overrides)}
    try:
        return own | {"mlflow.parentRunId": parent_run(logger, folder, folder)}
    except (Timeout, mlflow.exceptions.MlflowException, OSError) as error:
        print(f"stewart-train: job {job} runs ungrouped: its multirun's parent run: {error}", file=sys.stderr)
        return own


def final_status(statuses: Sequence[str]) -> str:
    """The parent's status from its jobs': FAILED if one failed, else KILLED if one was stopped (or none ran),
    else FINISHED."""
    if "FAILED" in statuses:
        return "FAILED"
    return "KILLED" if not statuses or any(s != "FINISHED" for s in statuses) else "FINISHED"


def _jobs(client: mlflow.MlflowClient, logger: LoggerSpec, parent: str) -> list[mlflow.entities.Run]:
    """The runs of the multirun whose parent run is `parent`."""
    return client.search_runs([experiment_id(logger)], f"tags.mlflow.parentRunId = '{parent}'")


def end_parent(logger: LoggerSpec, parent: str) -> None:
    """End the multirun's `parent` run as its jobs have ended so far (:func:`final_status`)."""
    client = mlflow.MlflowClient(logger.uri)
    client.set_terminated(parent, final_status([run.info.status for run in _jobs(client, logger, parent)]))


def end_if_running(logger: LoggerSpec, parent: str) -> None:
    """At the exit of the multirun's process: a `parent` still RUNNING (the multirun stopped before its end, with
    Ctrl-C or SIGTERM) ends as its jobs have, KILLED while one had not finished. A job's run whose process on this
    host is gone (a parallel launcher kills its workers as it stops) ends KILLED first; another host's is left
    to ``stewart-runs --stale``."""
    client = mlflow.MlflowClient(logger.uri)
    if client.get_run(parent).info.status != "RUNNING":
        return
    for child in _jobs(client, logger, parent):
        if stale(child, grace_s=math.inf):
            client.set_terminated(child.info.run_id, "KILLED")
    end_parent(logger, parent)


class MultirunParent(Callback):
    """Opens a training multirun's parent run as it starts and ends it as its jobs ended: at the multirun's end,
    or, stopped before it (Hydra then never reaches its end), as the multirun's process exits."""

    def on_multirun_start(self, config: DictConfig, **kwargs: Any) -> None:
        if config.hydra.job.name != TRAINING_JOB:
            return
        logger, parent = self._parent(config)
        if parent is not None:
            atexit.register(end_if_running, logger, parent)

    def on_multirun_end(self, config: DictConfig, **kwargs: Any) -> None:
        if config.hydra.job.name != TRAINING_JOB:
            return
        logger, parent = self._parent(config)
        if parent is not None:
            end_parent(logger, parent)

    @staticmethod
    def _parent(config: Mapping[str, Any]) -> tuple[LoggerSpec, str | None]:
        logger = LoggerSpec.from_config(config["logger"])
        folder = str(Path(config["hydra"]["sweep"]["dir"]).resolve())  # as each job resolves it
        try:
            return logger, parent_run(logger, folder, sweep_name(config["hydra"]["overrides"]["task"]) or folder)
        except (Timeout, mlflow.exceptions.MlflowException, OSError) as error:
            print(f"stewart-train: the multirun's parent run: {error}; its jobs run ungrouped", file=sys.stderr)
            return logger, None
