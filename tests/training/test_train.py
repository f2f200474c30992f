"""Training end to end on the smoke experiment: what MLflow holds, clipping, determinism, interruption, resume."""

import math
import shutil
import signal

import mlflow
import numpy as np
import pytest
import torch
from lightning.pytorch.callbacks import Callback
from omegaconf import OmegaConf

from stewart.config.compose import compose
from stewart.config.schemas import RunSpec
from stewart.core.errors import Stopped
from stewart.solvers.learned import LearnedFK
from stewart.tracking.spec import LoggerSpec
from stewart.training import fitting
from stewart.training import train as train_module
from stewart.training.record import stored_run_config
from stewart.training.train import train
from tests.conftest import ENCODER_OVERRIDES, Record, logged_runs, smoke


def test_a_smoke_run_logs_everything_to_mlflow(store):
    cfg = smoke(store, "eval.figures=true")
    metrics = train(cfg).metrics
    run = logged_runs(cfg).iloc[-1]
    client = mlflow.MlflowClient()
    info = client.get_run(run.run_id)
    assert info.info.status == "FINISHED"
    params = info.data.params
    assert params["model.hidden_size"] == "8"
    assert params["data.n_trajectories"] == "12"
    assert params["loss.velocity"] == "0.3"
    assert params["optim.lr"] == "0.005"
    assert {"git_commit", "git_dirty", "experiment_preset", "host", "torch_version"} <= info.data.tags.keys()
    assert info.data.tags["experiment_preset"] == "smoke"
    # the MLflow UI shows the experiment as model training, not in its GenAI view
    assert client.get_experiment(info.info.experiment_id).tags["mlflow.experimentKind"] == "custom_model_development"
    for key in ("train/loss", "train/loss_pose", "val/loss", "val/loss_acceleration", "lr", "epoch_time_s"):
        assert client.get_metric_history(run.run_id, key), key
    for key in ("test/rmse/x", "test/rmse/roll", "test/max_error/vz", "test/phase_delay_s/yaw", "test/mse/pose"):
        assert info.data.metrics[key] == pytest.approx(metrics[key])
    assert metrics["test/rmse_after_warmup/ax"] > 0
    artifacts = {a.path for a in client.list_artifacts(run.run_id)}
    artifacts |= {a.path for a in client.list_artifacts(run.run_id, "checkpoints")}
    assert {
        "config.yaml",
        "metrics.json",
        "accuracy.csv",
        "loss_curve.png",
        "pose.png",
        "velocity_acceleration.png",
        "checkpoints/best.ckpt",
        "checkpoints/last.ckpt",
    } <= artifacts


def test_a_run_without_figures_logs_the_rest(store):
    cfg = smoke(store)  # the store's eval.figures=false
    train(cfg)
    artifacts = {a.path for a in mlflow.MlflowClient().list_artifacts(logged_runs(cfg).iloc[-1].run_id)}
    assert {"config.yaml", "metrics.json", "accuracy.csv"} <= artifacts
    assert not {path for path in artifacts if path.endswith(".png")}


def test_a_run_stays_running_while_it_is_scored_after_fitting_and_ends_finished_once_scored(store, monkeypatch):
    seen = []
    scored = train_module.evaluate_and_log

    def watched(spec, dataset, fitted, run_id):
        seen.append(mlflow.MlflowClient().get_run(run_id).info.status)  # a run killed now must not be FINISHED
        return scored(spec, dataset, fitted, run_id)

    monkeypatch.setattr(train_module, "evaluate_and_log", watched)
    cfg = smoke(store)
    train(cfg)
    assert seen == ["RUNNING"]
    assert mlflow.MlflowClient().get_run(logged_runs(cfg).iloc[-1].run_id).info.status == "FINISHED"


def test_the_best_preset_trains_an_mlp_on_single_steps_end_to_end(store):
    settings = RunSpec.from_config(compose(["experiment=best", *store]))
    assert (settings.model.name, settings.data.window, settings.optim.schedule) == ("mlp", 1, "cosine")
    tiny = ["data.n_trajectories=12", "data.n_steps=50", "data.batch_size=64", "model.hidden_size=8"]
    metrics = train(
        compose(["experiment=best", *store, *tiny, "trainer.max_epochs=2", "trainer.progress_bar=false"])
    ).metrics
    assert math.isfinite(metrics["test/rmse/position"])
    assert logged_runs(compose(store)).iloc[-1]["tags.experiment_preset"] == "best"


class FinalStep(Callback):
    """The optimiser steps taken when training ends."""

    def on_train_end(self, trainer, pl_module):
        self.global_step = trainer.global_step


def test_max_steps_ends_training_at_that_optimiser_step_before_max_epochs(store):
    final = FinalStep()
    train(smoke(store, "trainer.max_steps=3"), callbacks=[final])
    assert final.global_step == 3  # smoke alone runs 4 epochs of 2 steps
    assert RunSpec.from_config(smoke(store)).trainer.max_steps is None  # no cap by default


class Hardware(Callback):
    """Records what the trainer ran on."""

    def on_train_start(self, trainer, pl_module):
        self.accelerator = type(trainer.accelerator).__name__
        self.precision = trainer.precision


def test_the_accelerator_devices_and_precision_come_from_the_trainer_config(store):
    seen = Hardware()
    train(smoke(store, "trainer.accelerator=cpu", "trainer.devices=1", "trainer.precision=64-true"), callbacks=[seen])
    assert (seen.accelerator, seen.precision) == ("CPUAccelerator", "64-true")
    default = RunSpec.from_config(smoke(store)).trainer
    assert (default.accelerator, default.device_count, default.precision) == ("auto", "auto", None)


@pytest.mark.parametrize(
    "learner",
    [[], ["model=fir", "model.window=9", "sensor=encoder", "sensor.window=9"]],
    ids=["network", "filter"],
)
def test_trainer_threads_set_torchs_threads_for_the_training_and_the_run_records_them(store, learner, monkeypatch):
    before = torch.get_num_threads()
    threads = 1 if before > 1 else 2  # not what torch has already, so that the test sees the setting take
    seen = []
    for role, trains in train_module.TRAINERS.items():  # what trains the network, the filter, the rate estimator
        monkeypatch.setitem(
            train_module.TRAINERS, role, lambda *a, _t=trains, **k: seen.append(torch.get_num_threads()) or _t(*a, **k)
        )
    train(smoke(store, *learner, f"trainer.threads={threads}"))
    assert seen == [threads]
    assert torch.get_num_threads() == before  # put back: the tests or runs after it in the process get torch's own
    assert list(logged_runs(smoke(store))["tags.torch_threads"]) == [str(threads)]


def test_gradients_are_clipped_to_the_configured_norm(store):
    record = Record()
    train(smoke(store, "trainer.gradient_clip_norm=0.001"), callbacks=[record])
    assert record.norms
    assert max(record.norms) <= 0.001 * (1 + 1e-4)


def test_same_config_and_seed_give_the_same_metrics(store):
    first, second = train(smoke(store)).metrics, train(smoke(store)).metrics
    assert first["test/rmse/x"] == second["test/rmse/x"]
    assert first["test/mse/acceleration"] == second["test/mse/acceleration"]


def test_an_interrupted_run_ends_killed_and_resumes_in_the_same_run(store):
    cfg = smoke(store)
    try:
        # Lightning turns a Ctrl-C raised in a step into exit(1); fit takes it back as the Ctrl-C it was
        with pytest.raises(Stopped) as stop:
            train(cfg, callbacks=[Record(stop_at_epoch=2)])
    finally:
        signal.signal(signal.SIGINT, signal.default_int_handler)  # Lightning ignores SIGINT after one
    killed = logged_runs(cfg).iloc[-1]
    assert killed.status == "KILLED"
    assert (stop.value.run_id, stop.value.exit_status) == (killed.run_id, 130)  # what the command's line names
    client = mlflow.MlflowClient()
    steps_before = max(m.step for m in client.get_metric_history(killed.run_id, "train/loss"))
    metrics = train(compose([*store, f"resume={killed.run_id}"])).metrics
    after = logged_runs(cfg)
    assert len(after) == 1
    assert after.iloc[-1].status == "FINISHED"
    epochs = [m.value for m in client.get_metric_history(killed.run_id, "epoch")]
    assert max(epochs) == 3  # the smoke experiment's 4 epochs, finished
    assert max(m.step for m in client.get_metric_history(killed.run_id, "train/loss")) > steps_before
    assert math.isfinite(metrics["test/rmse/x"])


class Frozen(Callback):
    """No optimiser step changes a weight, so no validation after it beats the best before."""

    def on_before_optimizer_step(self, trainer, pl_module, optimizer):
        optimizer.zero_grad(set_to_none=True)  # Adam leaves a parameter without a gradient as it is


def best_step(run_id: str, tmp_path) -> int:
    """The optimiser step of the best checkpoint the run holds in the store."""
    path = mlflow.artifacts.download_artifacts(run_id=run_id, artifact_path="checkpoints/best.ckpt", dst_path=tmp_path)
    return torch.load(path, map_location="cpu", weights_only=False)["global_step"]


@pytest.mark.parametrize("host_runs", ["same folder", "another folder"])
def test_a_run_resumed_without_its_local_files_keeps_the_best_checkpoint_it_had(
    store, tmp_path, monkeypatch, host_runs
):
    cfg = smoke(store)
    try:
        with pytest.raises(Stopped):
            train(cfg, callbacks=[Record(stop_at_epoch=2)])
    finally:
        signal.signal(signal.SIGINT, signal.default_int_handler)
    run_id = logged_runs(cfg).iloc[-1].run_id
    best_before = min(m.value for m in mlflow.MlflowClient().get_metric_history(run_id, "val/loss"))
    step_before = best_step(run_id, tmp_path / "before")
    shutil.rmtree(fitting.RUNS_DIR / run_id)  # the host that trained it is gone
    if host_runs == "another folder":
        monkeypatch.setattr(fitting, "RUNS_DIR", tmp_path / "another-host")
    metrics = train(compose([*store, f"resume={run_id}"]), callbacks=[Frozen()]).metrics
    assert logged_runs(cfg).iloc[-1].status == "FINISHED"
    assert metrics["val/best_loss"] == pytest.approx(best_before)
    assert best_step(run_id, tmp_path / "after") == step_before  # not replaced by a no better one


def test_a_run_logged_before_later_config_keys_reads_back_as_it_was_trained(store):
    cfg = smoke(store)
    train(cfg)
    run_id = logged_runs(cfg).iloc[-1].run_id
    old = OmegaConf.to_container(cfg, resolve=True)
    for group, key in [("data", "burn_in"), ("data", "inputs"), ("model", "initial_state"), ("trainer", "max_steps")]:
        del old[group][key]
    del old["sensor"]
    old["model"] |= {"window": None, "correction_window": 0}  # before the model group's split, every kind's keys
    with mlflow.start_run(run_id=run_id):
        mlflow.log_text(OmegaConf.to_yaml(OmegaConf.create(old)), "config.yaml")  # as an older stewart left it
    spec = RunSpec.from_config(stored_run_config(LoggerSpec.from_config(cfg.logger), run_id))
    assert (spec.data.burn_in, spec.data.inputs, spec.sensor.name) == (0, "lengths_rates_accels", "ideal")
    assert (spec.model.initial_state, spec.trainer.max_steps) == ("zero", None)
    assert spec.model == RunSpec.from_config(cfg).model


def test_resuming_a_missing_run_names_it(store):
    with pytest.raises(LookupError, match="no MLflow run 'nope'"):
        train(compose([*store, "resume=nope"]))


@pytest.mark.parametrize(
    ("overrides", "key"),
    [
        (["data.inputs=rates"], "data.inputs"),
        (["sensor.window=60"], r"sensor\.window \(60\) is longer than the data \(50 steps\)"),
        (["sensor.resolution_um=-1"], "sensor.resolution_um"),
    ],
)
def test_a_bad_sensor_or_inputs_value_names_the_key(overrides, key):
    with pytest.raises(ValueError, match=key):
        RunSpec.from_config(compose([*ENCODER_OVERRIDES, *overrides]))


def test_a_lengths_only_encoder_run_carries_its_sensor_and_inputs(tmp_path, live_store):
    cfg = compose([*ENCODER_OVERRIDES, *live_store, "data.inputs=lengths"])
    first, second = train(cfg).metrics, train(cfg).metrics
    assert first["test/rmse/x"] == second["test/rmse/x"]  # fixed test noise: reproducible metrics
    mlflow.set_tracking_uri(LoggerSpec.from_config(cfg.logger).uri)
    run_id = mlflow.search_runs(experiment_names=["stewart"]).iloc[0].run_id
    learned = LearnedFK.load(run_id, LoggerSpec.from_config(cfg.logger))
    assert learned.model.inputs == "lengths"
    assert learned.sensor.name == "encoder"
    assert learned.sensor.window == 9
    lengths = np.full((1, 50, 6), 2.2)
    assert learned.predict(lengths)[0].shape == (1, 50, 6)
