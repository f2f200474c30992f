"""MLflow run queries: a study's children, a preset's latest run, a run by id, the newest matching run."""

import mlflow
import pytest

from stewart.config.compose import compose
from stewart.tracking.heartbeat import PROCESS_TAG, Process
from stewart.tracking.queries import (
    find_run,
    latest_preset_run,
    latest_run,
    resumable_preset_run,
    study_parents,
    study_runs,
)
from stewart.tracking.spec import LoggerSpec
from tests.conftest import copy_of


def test_a_study_has_its_finished_children_oldest_first_and_its_parent_apart(sweep_store):
    arch = study_runs("ablation_arch")
    assert len(arch) == 4
    assert len(study_runs("ablation_loss")) == 4
    assert list(arch["start_time"]) == sorted(arch["start_time"])
    assert set(arch["tags.experiment_preset"]) != {"sweep"}
    (parent,) = study_parents("ablation_arch").run_id
    assert parent not in set(arch.run_id)


def test_the_latest_preset_run_is_the_newest_finished_one_no_sweep_started(tmp_path, blank_store):
    mlflow.set_tracking_uri(copy_of(blank_store, tmp_path / "m.db"))
    client = mlflow.MlflowClient()
    experiment = client.create_experiment("stewart")

    def run(status="FINISHED", **tags):
        rid = client.create_run(experiment, tags={"experiment_preset": "best", **tags}).info.run_id
        if status != "RUNNING":
            client.set_terminated(rid, status)
        return rid

    older = run()
    newest = run()
    run(study="best_ablation")  # newer, but a sweep's trial
    run(status="FAILED")
    assert latest_preset_run("best").run_id == newest != older
    assert latest_preset_run("mixture") is None
    assert find_run(older).run_id == older
    with pytest.raises(LookupError, match="no MLflow run 'nope'"):
        find_run("nope")
    logger = LoggerSpec.from_config(compose([f"logger.tracking_uri=sqlite:///{tmp_path / 'm.db'}"]).logger)
    assert latest_run(logger, "tags.experiment_preset = 'best'") in {newest} | set(study_runs("best_ablation").run_id)
    with pytest.raises(LookupError, match="train one with stewart-train"):
        latest_run(logger, "tags.experiment_preset = 'paper'")


def test_a_preset_run_that_stopped_with_its_checkpoint_stored_is_resumable_until_one_finishes(tmp_path, blank_store):
    mlflow.set_tracking_uri(copy_of(blank_store, tmp_path / "m.db"))
    client = mlflow.MlflowClient()
    experiment = client.create_experiment("stewart", artifact_location=str(tmp_path / "artifacts"))
    checkpoint = tmp_path / "last.ckpt"
    checkpoint.write_bytes(b"a checkpoint")

    def run(status, stored=True, **tags):
        rid = client.create_run(experiment, tags={"experiment_preset": "best", **tags}).info.run_id
        if stored:
            client.log_artifact(rid, str(checkpoint), "checkpoints")
        if status != "RUNNING":
            client.set_terminated(rid, status)
        return rid

    assert resumable_preset_run("best") is None
    killed = run("KILLED")
    run("KILLED", study="best_ablation")  # a sweep's trial: its sweep resumes it
    run("FAILED", stored=False)  # nothing to resume from
    assert resumable_preset_run("best") == killed
    gone = Process.current().tag().rsplit("/", 1)[0] + "/0.0"  # this pid, but a process that started in 1970
    orphan = run("RUNNING", **{PROCESS_TAG: gone})
    run("RUNNING", **{PROCESS_TAG: Process.current().tag()})  # this process runs it: not to resume
    assert resumable_preset_run("best") == orphan  # killed with SIGKILL: it says RUNNING, nothing runs it
    run("FINISHED")
    assert resumable_preset_run("best") is None  # a newer run finished: nothing is left to resume
