"""Faults, for real: a training process killed with SIGKILL resumes from the checkpoint its MLflow run holds,
on a host that has none of its local files, in the same run."""

import collections
import shutil
import signal
import subprocess
import sys
import time

import mlflow
import torch

from stewart.settings import compose
from stewart.train import RUNS_DIR, train

DEADLINE_S = 120


def test_a_run_killed_with_sigkill_resumes_from_its_mlflow_checkpoint_in_the_same_run(tmp_path):
    store = [
        f"logger.tracking_uri=sqlite:///{tmp_path / 'mlflow.db'}",
        f"logger.artifact_location={tmp_path / 'artifacts'}",
        f"data.cache_dir={tmp_path / 'cache'}",
    ]
    smoke = ["experiment=smoke", "trainer.max_epochs=60", "trainer.patience=1000", *store]
    process = subprocess.Popen(
        [sys.executable, "-m", "stewart.train", *smoke], stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL
    )
    mlflow.set_tracking_uri(f"sqlite:///{tmp_path / 'mlflow.db'}")
    client = mlflow.MlflowClient()
    try:
        deadline = time.monotonic() + DEADLINE_S
        run_id = None
        while time.monotonic() < deadline and process.poll() is None:
            found = mlflow.search_runs(search_all_experiments=True) if (tmp_path / "mlflow.db").exists() else []
            if len(found):
                run_id = str(found.run_id.iloc[0])
                if "checkpoints/last.ckpt" in {a.path for a in client.list_artifacts(run_id, "checkpoints")}:
                    break
            time.sleep(0.1)
        assert process.poll() is None, "training ended before it could be killed"
        process.send_signal(signal.SIGKILL)
        process.wait(timeout=30)
    finally:
        process.kill()
    assert client.get_run(run_id).info.status == "RUNNING"  # what a SIGKILL leaves behind
    shutil.rmtree(RUNS_DIR / run_id, ignore_errors=True)  # another host: no local checkpoint
    saved = mlflow.artifacts.download_artifacts(
        run_id=run_id, artifact_path="checkpoints/last.ckpt", dst_path=str(tmp_path)
    )
    checkpoint_step = torch.load(saved, map_location="cpu", weights_only=False)["global_step"]
    before = {(m.step, m.timestamp) for m in client.get_metric_history(run_id, "train/loss")}
    resumed_at = int(time.time() * 1000)
    train(compose([*store, f"resume={run_id}"]))
    assert len(mlflow.search_runs(search_all_experiments=True)) == 1  # no second run
    assert client.get_run(run_id).info.status == "FINISHED"
    history = client.get_metric_history(run_id, "train/loss")
    after = [m.step for m in history if m.timestamp >= resumed_at]
    assert checkpoint_step > 0
    assert min(after) > checkpoint_step  # it went on from the checkpoint, not from step 0
    assert max(m.value for m in client.get_metric_history(run_id, "epoch")) == 59
    logged = collections.Counter(m.step for m in history)
    assert all(count == 1 for step, count in logged.items() if step <= checkpoint_step)
    assert len(before) >= 1
