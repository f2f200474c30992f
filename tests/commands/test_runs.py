"""`stewart-runs`: which RUNNING runs nothing runs any more, told by their process or their silence."""

import subprocess

import mlflow
import psutil

from stewart.commands import runs
from stewart.config.compose import compose
from stewart.tracking.heartbeat import PROCESS_TAG, Process
from stewart.tracking.spec import LoggerSpec
from stewart.tracking.store import experiment_id


def test_stewart_runs_lists_and_ends_a_run_whose_process_is_gone_but_not_a_live_one(live_store, capsys):
    gone = subprocess.Popen(["sleep", "0.1"])
    dead = Process(Process.current().host, gone.pid, psutil.Process(gone.pid).create_time())
    gone.wait()
    client = mlflow.MlflowClient()
    experiment = experiment_id(LoggerSpec.from_config(compose(live_store).logger))
    orphan = client.create_run(experiment, tags={PROCESS_TAG: dead.tag()}).info.run_id
    live = client.create_run(experiment, tags={PROCESS_TAG: Process.current().tag()}).info.run_id
    silent = client.create_run(experiment, tags={PROCESS_TAG: "elsewhere/1/0.0"}).info.run_id  # another host
    runs.main(["--stale", "--kill", "--grace", "3600", *live_store])
    out = capsys.readouterr().out
    assert orphan in out
    assert live not in out
    assert silent not in out  # it started just now: within the grace period
    assert [client.get_run(r).info.status for r in (orphan, live, silent)] == ["KILLED", "RUNNING", "RUNNING"]
    runs.main(["--stale", "--grace", "0", *live_store])
    assert silent in capsys.readouterr().out
