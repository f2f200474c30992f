"""Runs that always end: FAILED on an exception, and a stale run ended KILLED before it reopens."""

import subprocess

import mlflow
import psutil
import pytest

from stewart.config.compose import compose
from stewart.tracking.heartbeat import PROCESS_TAG, Process
from stewart.tracking.runs import reopen
from stewart.tracking.spec import LoggerSpec
from stewart.tracking.store import experiment_id
from stewart.training.train import train
from tests.conftest import Record, logged_runs, smoke


def test_reopening_a_stale_run_ends_it_killed_first_and_a_live_or_recent_one_is_refused(live_store):
    gone = subprocess.Popen(["sleep", "0.1"])
    dead = Process(Process.current().host, gone.pid, psutil.Process(gone.pid).create_time())
    gone.wait()
    client = mlflow.MlflowClient()
    logger = LoggerSpec.from_config(compose(live_store).logger)
    orphan = client.create_run(experiment_id(logger), tags={PROCESS_TAG: dead.tag()}).info.run_id
    reopen(logger, orphan)
    assert client.get_run(orphan).info.status == "KILLED"  # so it says so even if the resume fails before starting
    live = client.create_run(experiment_id(logger), tags={PROCESS_TAG: Process.current().tag()}).info.run_id
    with pytest.raises(ValueError, match=f"still running, in process {Process.current().pid}"):
        reopen(logger, live)
    elsewhere = client.create_run(experiment_id(logger), tags={PROCESS_TAG: "elsewhere/1/0.0"}).info.run_id
    with pytest.raises(ValueError, match="RUNNING on elsewhere"):
        reopen(logger, elsewhere)  # it beat (started) just now: maybe alive on its host


def test_a_failing_run_ends_failed(store):
    cfg = smoke(store)
    with pytest.raises(RuntimeError, match="stopped by the test"):
        train(cfg, callbacks=[Record(stop_at_epoch=1, error=RuntimeError)])
    assert logged_runs(cfg).iloc[-1].status == "FAILED"
