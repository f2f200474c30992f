"""MLflow run queries, one home for each: every report, benchmark and command finds its runs here.

Each searches every experiment of the store in force (``mlflow.set_tracking_uri``) and returns rows of
``mlflow.search_runs`` (``params.*``, ``metrics.*``, ``tags.*`` columns).
"""

from __future__ import annotations

import mlflow
import pandas as pd

from stewart.tracking.heartbeat import stale
from stewart.tracking.spec import LoggerSpec
from stewart.tracking.store import CHECKPOINTS, LAST

FINISHED = "attributes.status = 'FINISHED'"
SWEEP_PARENT = "sweep"  # the experiment_preset tag of a sweep's parent run


def search(filter_string: str, newest_first: bool = True, max_results: int | None = None) -> pd.DataFrame:
    """The runs matching `filter_string` (MLflow's search syntax), newest or oldest first."""
    order = "DESC" if newest_first else "ASC"
    extra = {} if max_results is None else {"max_results": max_results}
    return mlflow.search_runs(
        search_all_experiments=True, filter_string=filter_string, order_by=[f"attributes.start_time {order}"], **extra
    )


def find_run(run_id: str) -> pd.Series:
    """One run by id; LookupError naming it if the store has none."""
    found = search(f"attributes.run_id = '{run_id}'")
    if found.empty:
        raise LookupError(f"no MLflow run {run_id!r} in {mlflow.get_tracking_uri()}")
    return found.iloc[0]


def preset_runs(preset: str) -> pd.DataFrame:
    """The finished runs of ``experiment=<preset>``, sweep trials included, newest first."""
    return search(f"tags.experiment_preset = '{preset}' and {FINISHED}")


def latest_preset_run(preset: str) -> pd.Series | None:
    """The latest finished ``experiment=<preset>`` run that no sweep started, or None."""
    runs = preset_runs(preset)
    if "tags.study" in runs:
        runs = runs[runs["tags.study"].isna()]
    return None if runs.empty else runs.iloc[0]


def resumable_preset_run(preset: str) -> str | None:
    """The newest ``experiment=<preset>`` run outside a sweep that ended KILLED or FAILED, or says RUNNING with
    nothing running it (a SIGKILL, a lost machine: :func:`~stewart.tracking.heartbeat.stale`), with its last
    checkpoint stored (``stewart-train resume=<id>`` continues it), unless a finished one is newer; or None."""
    runs = search(f"tags.experiment_preset = '{preset}'")
    if "tags.study" in runs:
        runs = runs[runs["tags.study"].isna()]
    client = mlflow.MlflowClient()
    for _, run in runs.iterrows():
        if run["status"] == "FINISHED":
            return None
        stopped = run["status"] in ("KILLED", "FAILED") or stale(client.get_run(run.run_id))
        stored = {a.path for a in client.list_artifacts(run.run_id, CHECKPOINTS)}
        if stopped and f"{CHECKPOINTS}/{LAST}" in stored:
            return str(run.run_id)
    return None


def study_runs(study: str) -> pd.DataFrame:
    """The finished child runs of `study` (one a trial), oldest first."""
    runs = search(f"tags.study = '{study}' and {FINISHED}", newest_first=False)
    if runs.empty:
        return runs
    return runs[runs["tags.experiment_preset"] != SWEEP_PARENT].reset_index(drop=True)


def study_parents(study: str) -> pd.DataFrame:
    """The parent runs that `stewart-sweep` opened for `study`, newest first, whatever their status."""
    return search(f"tags.study = '{study}' and tags.experiment_preset = '{SWEEP_PARENT}'")


def latest_run(logger: LoggerSpec, filter_string: str) -> str:
    """The id of the newest finished run of `logger`'s store matching `filter_string`; LookupError if none."""
    mlflow.set_tracking_uri(logger.uri)
    found = search(f"{filter_string} and {FINISHED}", max_results=1)
    if found.empty:
        raise LookupError(f"no finished run with {filter_string} in {logger.uri}: train one with stewart-train")
    return str(found.run_id.iloc[0])
