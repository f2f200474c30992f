"""`stewart-runs`: which RUNNING runs nothing runs any more, told by their process or their silence."""

import subprocess

import mlflow
import psutil
import pytest

from stewart import runs
from stewart.settings import compose
from stewart.tracking import PROCESS_TAG, LoggerSpec, Process, reopen


@pytest.fixture
def store(tmp_path):
    mlflow.set_tracking_uri(f"sqlite:///{tmp_path / 'mlflow.db'}")
    return [f"logger.tracking_uri=sqlite:///{tmp_path / 'mlflow.db'}", f"logger.artifact_location={tmp_path / 'a'}"]


def test_stewart_runs_lists_and_ends_a_run_whose_process_is_gone_but_not_a_live_one(store, capsys):
    gone = subprocess.Popen(["sleep", "0.1"])
    dead = Process(Process.current().host, gone.pid, psutil.Process(gone.pid).create_time())
    gone.wait()
    client = mlflow.MlflowClient()
    experiment = LoggerSpec.from_config(compose(store).logger).experiment_id()
    orphan = client.create_run(experiment, tags={PROCESS_TAG: dead.tag()}).info.run_id
    live = client.create_run(experiment, tags={PROCESS_TAG: Process.current().tag()}).info.run_id
    silent = client.create_run(experiment, tags={PROCESS_TAG: "elsewhere/1/0.0"}).info.run_id  # another host
    runs.main(["--stale", "--kill", "--grace", "3600", *store])
    out = capsys.readouterr().out
    assert orphan in out
    assert live not in out
    assert silent not in out  # it started just now: within the grace period
    assert [client.get_run(r).info.status for r in (orphan, live, silent)] == ["KILLED", "RUNNING", "RUNNING"]
    runs.main(["--stale", "--grace", "0", *store])
    assert silent in capsys.readouterr().out


def test_reopening_a_stale_run_ends_it_killed_first_and_a_live_or_recent_one_is_refused(store):
    gone = subprocess.Popen(["sleep", "0.1"])
    dead = Process(Process.current().host, gone.pid, psutil.Process(gone.pid).create_time())
    gone.wait()
    client = mlflow.MlflowClient()
    logger = LoggerSpec.from_config(compose(store).logger)
    orphan = client.create_run(logger.experiment_id(), tags={PROCESS_TAG: dead.tag()}).info.run_id
    reopen(logger, orphan)
    assert client.get_run(orphan).info.status == "KILLED"  # so it says so even if the resume fails before starting
    live = client.create_run(logger.experiment_id(), tags={PROCESS_TAG: Process.current().tag()}).info.run_id
    with pytest.raises(ValueError, match=f"still running, in process {Process.current().pid}"):
        reopen(logger, live)
    elsewhere = client.create_run(logger.experiment_id(), tags={PROCESS_TAG: "elsewhere/1/0.0"}).info.run_id
    with pytest.raises(ValueError, match="RUNNING on elsewhere"):
        reopen(logger, elsewhere)  # it beat (started) just now: maybe alive on its host
