"""A multirun's jobs find one parent run by the multirun's folder, however many start at once and wherever they
run; a job whose parent cannot be found or made still runs, ungrouped, saying why; the parent ends as its jobs
did."""

import os

import mlflow
import pytest
from filelock import Timeout

from stewart.tracking import multirun
from stewart.tracking.multirun import final_status, job_tags, parent_run
from stewart.tracking.spec import LoggerSpec
from tests.tracking.conftest import released_at_a_barrier

WORKERS = 4


def job(folder: str, barrier, failures, ids) -> None:
    """At the barrier with the others, get-or-create the parent of one multirun on a fresh store."""
    spec = LoggerSpec(tracking_uri=f"sqlite:///{folder}/m.db", artifact_location=folder, experiment_name="x")
    barrier.wait(timeout=60)
    try:
        ids.append(parent_run(spec, f"{folder}/multirun/0", "model.hidden_size=4,6"))
    except Exception as error:
        failures.append(f"{os.getpid()}: {type(error).__name__}: {error}")


@pytest.mark.slow
def test_jobs_starting_at_once_on_a_fresh_store_make_one_parent(tmp_path):
    failures, ids = released_at_a_barrier(job, WORKERS, str(tmp_path))
    assert failures == []
    assert len(ids) == WORKERS
    assert len(set(ids)) == 1
    mlflow.set_tracking_uri(f"sqlite:///{tmp_path}/m.db")
    assert mlflow.get_run(ids[0]).info.run_name == "model.hidden_size=4,6"


def test_another_multiruns_folder_gets_its_own_parent(tmp_path, blank_store):
    spec = LoggerSpec(tracking_uri=f"sqlite:///{tmp_path}/m.db", artifact_location=str(tmp_path), experiment_name="x")
    first = parent_run(spec, "/runs/a", "a")
    assert parent_run(spec, "/runs/a", "ignored") == first
    assert parent_run(spec, "/runs/b", "b") != first


def test_a_job_whose_parent_cannot_be_made_runs_ungrouped_and_says_why(tmp_path, monkeypatch, capsys):
    def held(*_args):
        raise Timeout(f"{tmp_path}/m.db.multirun-parent.lock")

    monkeypatch.setattr(multirun, "parent_run", held)
    spec = LoggerSpec(tracking_uri=f"sqlite:///{tmp_path}/m.db", artifact_location=str(tmp_path), experiment_name="x")
    tags = job_tags(spec, "/runs/a", 3, ["model.hidden_size=4"])
    assert tags == {"multirun": "/runs/a", "multirun_job": "3", "multirun_overrides": "model.hidden_size=4"}
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1
    assert err[0].startswith("stewart-train: job 3 runs ungrouped: its multirun's parent run:")
    assert "multirun-parent.lock" in err[0]


def test_the_parent_ends_failed_if_a_job_failed_killed_if_one_was_stopped_else_finished():
    assert final_status(["FINISHED", "FINISHED"]) == "FINISHED"
    assert final_status(["FINISHED", "KILLED"]) == "KILLED"
    assert final_status(["KILLED", "FAILED", "FINISHED"]) == "FAILED"
    assert final_status([]) == "KILLED"
