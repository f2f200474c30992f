"""Training end to end on the smoke experiment: what MLflow holds, the schedule, clipping, failure, resume, multirun."""

import math
import signal
import subprocess
import sys

import mlflow
import pytest
import torch
from hydra.errors import ConfigCompositionException
from lightning.pytorch.callbacks import Callback
from omegaconf import OmegaConf

from stewart.evaluate import load_export
from stewart.model import LossSpec, load_model, weighted_loss
from stewart.settings import RunSpec, compose
from stewart.tracking import LoggerSpec, stored_config
from stewart.train import build, train


@pytest.fixture
def store(tmp_path):
    """Overrides that send runs, artifacts and data caches to a temporary place."""
    return [
        f"logger.tracking_uri=sqlite:///{tmp_path / 'mlflow.db'}",
        f"logger.artifact_location={tmp_path / 'artifacts'}",
        f"data.cache_dir={tmp_path / 'cache'}",
    ]


def smoke(store, *extra):
    return compose(["experiment=smoke", *store, *extra])


def runs(cfg):
    mlflow.set_tracking_uri(LoggerSpec.from_config(cfg.logger).uri)
    return mlflow.search_runs(experiment_names=["stewart"], order_by=["start_time ASC"])


class Record(Callback):
    """Gradient norms after clipping, and optionally an interruption at the start of an epoch."""

    def __init__(self, stop_at_epoch=None, error=KeyboardInterrupt):
        self.norms, self.stop_at_epoch, self.error = [], stop_at_epoch, error

    def on_before_zero_grad(self, trainer, pl_module, optimizer):
        grads = [p.grad.norm() for p in pl_module.parameters() if p.grad is not None]
        if grads:
            self.norms.append(float(torch.linalg.vector_norm(torch.stack(grads))))

    def on_train_epoch_start(self, trainer, pl_module):
        if trainer.current_epoch == self.stop_at_epoch:
            raise self.error("stopped by the test")


def test_a_smoke_run_logs_everything_to_mlflow(store):
    cfg = smoke(store)
    metrics = train(cfg)
    run = runs(cfg).iloc[-1]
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


def test_the_best_checkpoint_alone_predicts_in_physical_units(store):
    cfg = smoke(store)
    metrics = train(cfg)
    run_id = runs(cfg).iloc[-1].run_id
    model = load_model(run_id, LoggerSpec.from_config(cfg.logger))
    assert model.platform.base_radius == 1.5
    settings = RunSpec.from_config(cfg)
    from stewart.data import build_dataset
    from stewart.evaluate import evaluate_split

    dataset = build_dataset(settings.platform, settings.trajectory, settings.data, settings.seed)
    again = evaluate_split(model, dataset, "test", settings.eval, settings.sensor).metrics
    assert again["test/rmse/x"] == pytest.approx(metrics["test/rmse/x"], rel=1e-6)


def test_learning_rate_drops_by_the_factor_at_the_configured_epoch(store):
    cfg = smoke(store, "optim.lr_decay_every=2", "optim.lr_decay=0.2")
    train(cfg)
    history = mlflow.MlflowClient().get_metric_history(runs(cfg).iloc[-1].run_id, "lr")
    by_epoch = [m.value for m in sorted(history, key=lambda m: m.step)]
    assert by_epoch == pytest.approx([0.005, 0.005, 0.001, 0.001])


def test_cosine_schedule_anneals_from_lr_towards_zero_over_the_run(store):
    cfg = smoke(store, "optim.schedule=cosine", "optim.lr=0.01", "trainer.max_epochs=4")
    train(cfg)
    history = mlflow.MlflowClient().get_metric_history(runs(cfg).iloc[-1].run_id, "lr")
    by_epoch = [m.value for m in sorted(history, key=lambda m: m.step)]
    assert by_epoch == pytest.approx([0.01 * (1 + math.cos(math.pi * k / 4)) / 2 for k in range(4)])


def test_the_best_preset_trains_an_mlp_on_single_steps_end_to_end(store):
    settings = RunSpec.from_config(compose(["experiment=best", *store]))
    assert (settings.model.name, settings.data.window, settings.optim.schedule) == ("mlp", 1, "cosine")
    tiny = ["data.n_trajectories=12", "data.n_steps=50", "data.batch_size=64", "model.hidden_size=8"]
    metrics = train(compose(["experiment=best", *store, *tiny, "trainer.max_epochs=2", "trainer.progress_bar=false"]))
    assert math.isfinite(metrics["test/rmse/position"])
    assert runs(compose(store)).iloc[-1]["tags.experiment_preset"] == "best"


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


@pytest.mark.filterwarnings("ignore:You are trying to `self.log\\(\\)`")  # a loss outside a Trainer
def test_the_burn_in_steps_of_a_window_are_left_out_of_the_loss(store):
    _, model = build(RunSpec.from_config(smoke(store, "data.window=10", "data.burn_in=4")))
    inputs = torch.randn(3, 10, 18)
    with torch.no_grad():
        last = model(inputs)[:, 4:]
        assert float(model.training_step((inputs, last), 0)) == 0.0  # scored on the last 6 steps only
        assert float(model.training_step((inputs, model(inputs)[:, :6]), 0)) > 0.0
    assert train(smoke(store, "data.window=10", "data.burn_in=4"))["test/rmse/x"] > 0


def test_gradients_are_clipped_to_the_configured_norm(store):
    record = Record()
    train(smoke(store, "trainer.gradient_clip_norm=0.001"), callbacks=[record])
    assert record.norms
    assert max(record.norms) <= 0.001 * (1 + 1e-4)


def test_loss_weights_combine_group_mses_as_eq_3_8():
    target = torch.zeros(2, 5, 18)
    prediction = torch.cat([torch.full((2, 5, 6), 1.0), torch.full((2, 5, 6), 2.0), torch.full((2, 5, 6), 3.0)], -1)
    parts = weighted_loss(prediction, target, LossSpec(name="B", pose=1.0, velocity=0.3, acceleration=0.05))
    assert float(parts["pose"]) == 1.0
    assert float(parts["velocity"]) == 4.0
    assert float(parts["acceleration"]) == 9.0
    assert float(parts["total"]) == pytest.approx(1.0 + 0.3 * 4 + 0.05 * 9)


def test_same_config_and_seed_give_the_same_metrics(store):
    first, second = train(smoke(store)), train(smoke(store))
    assert first["test/rmse/x"] == second["test/rmse/x"]
    assert first["test/mse/acceleration"] == second["test/mse/acceleration"]


def test_a_failing_run_ends_failed(store):
    cfg = smoke(store)
    with pytest.raises(RuntimeError, match="stopped by the test"):
        train(cfg, callbacks=[Record(stop_at_epoch=1, error=RuntimeError)])
    assert runs(cfg).iloc[-1].status == "FAILED"


def test_an_interrupted_run_ends_killed_and_resumes_in_the_same_run(store):
    cfg = smoke(store)
    try:
        with pytest.raises(SystemExit):  # Lightning turns Ctrl-C into exit(1)
            train(cfg, callbacks=[Record(stop_at_epoch=2)])
    finally:
        signal.signal(signal.SIGINT, signal.default_int_handler)  # Lightning ignores SIGINT after one
    killed = runs(cfg).iloc[-1]
    assert killed.status == "KILLED"
    client = mlflow.MlflowClient()
    steps_before = max(m.step for m in client.get_metric_history(killed.run_id, "train/loss"))
    metrics = train(compose([*store, f"resume={killed.run_id}"]))
    after = runs(cfg)
    assert len(after) == 1
    assert after.iloc[-1].status == "FINISHED"
    epochs = [m.value for m in client.get_metric_history(killed.run_id, "epoch")]
    assert max(epochs) == 3  # the smoke experiment's 4 epochs, finished
    assert max(m.step for m in client.get_metric_history(killed.run_id, "train/loss")) > steps_before
    assert math.isfinite(metrics["test/rmse/x"])


def test_a_run_logged_before_later_config_keys_reads_back_as_it_was_trained(store):
    cfg = smoke(store)
    train(cfg)
    run_id = runs(cfg).iloc[-1].run_id
    old = OmegaConf.to_container(cfg, resolve=True)
    for group, key in [("data", "burn_in"), ("data", "inputs"), ("model", "initial_state"), ("trainer", "max_steps")]:
        del old[group][key]
    del old["sensor"]
    with mlflow.start_run(run_id=run_id):
        mlflow.log_text(OmegaConf.to_yaml(OmegaConf.create(old)), "config.yaml")  # as an older stewart left it
    spec = RunSpec.from_config(stored_config(LoggerSpec.from_config(cfg.logger), run_id))
    assert (spec.data.burn_in, spec.data.inputs, spec.sensor.name) == (0, "lengths_rates_accels", "ideal")
    assert (spec.model.initial_state, spec.trainer.max_steps) == ("zero", None)
    assert spec.model == RunSpec.from_config(cfg).model


def test_resuming_a_missing_run_names_it(store):
    with pytest.raises(LookupError, match="no MLflow run 'nope'"):
        train(compose([*store, "resume=nope"]))


@pytest.mark.parametrize(
    ("overrides", "key"),
    [
        (["model.hidden_size=abc"], "model.hidden_size"),
        (["optim.schedule=linear"], "optim.schedule"),
        (["model.skip=maybe"], "model.skip"),
        (["model=mlp", "model.activation=relu"], "model.activation"),
        (["model.initial_state=random"], "model.initial_state"),
        (["model=mlp", "model.initial_state=learned"], "model.initial_state"),
        (["trainer.accelerator=tpu"], "trainer.accelerator"),
        (["trainer.devices=0"], "trainer.devices"),
        (["trainer.precision=8-bit"], "trainer.precision"),
    ],
)
def test_a_mistyped_value_is_a_clear_error(store, overrides, key):
    with pytest.raises(ValueError, match=key.replace(".", r"\.")):
        RunSpec.from_config(smoke(store, *overrides))


def test_an_unknown_key_is_rejected_by_hydra(store):
    with pytest.raises(ConfigCompositionException, match="hiden_size"):
        smoke(store, "model.hiden_size=4")


def test_multirun_launches_one_mlflow_run_a_job(store, tmp_path):
    subprocess.run(
        [
            sys.executable,
            "-m",
            "stewart.train",
            "--multirun",
            "experiment=smoke",
            "model.hidden_size=4,6",
            *store,
            f"hydra.sweep.dir={tmp_path / 'multirun'}",
        ],
        check=True,
        capture_output=True,
    )
    found = runs(smoke(store))
    assert sorted(found["params.model.hidden_size"]) == ["4", "6"]
    assert set(found.status) == {"FINISHED"}


def test_evaluate_cli_prints_tables_7_to_9_for_a_run_and_an_export(store, tmp_path):
    cfg = smoke(store, f"data.export_dir={tmp_path / 'export'}")
    train(cfg)
    run_id = runs(cfg).iloc[-1].run_id
    subprocess.run(
        [
            sys.executable,
            "-m",
            "stewart.generate",
            "experiment=smoke",
            *store,
            f"data.export_dir={tmp_path / 'export'}",
        ],
        check=True,
        capture_output=True,
    )
    logger = [a for a in store if a.startswith("logger.")]
    out = subprocess.run(
        [
            sys.executable,
            "-m",
            "stewart.evaluate",
            f"run={run_id}",
            f"dataset={tmp_path / 'export' / 'test.npz'}",
            f"out={tmp_path / 'tables'}",
            *logger,
        ],
        check=True,
        capture_output=True,
        text=True,
    ).stdout
    assert "paper_rmse" in out
    assert "yaw" in out
    assert (tmp_path / "tables" / "tables_7_9.csv").is_file()
    inputs, _, dt = load_export(tmp_path / "export" / "test.npz")
    assert inputs.shape[2] == 18
    assert dt == pytest.approx(0.02)


def test_evaluate_names_what_is_missing(store, tmp_path):
    logger = LoggerSpec.from_config(compose(store).logger)
    with pytest.raises(LookupError, match="no MLflow run 'abc123'"):
        load_model("abc123", logger)
    with pytest.raises(FileNotFoundError, match="no checkpoint file"):
        load_model(str(tmp_path / "missing.ckpt"), logger)
    with pytest.raises(FileNotFoundError, match="no dataset file"):
        load_export(tmp_path / "missing.npz")
    bad = tmp_path / "bad.npz"
    import numpy as np

    np.savez(
        bad,
        inputs=np.zeros((1, 3, 18)),
        targets=np.zeros((1, 3, 18)),
        t=np.arange(3) * 0.02,
        input_names=np.array(["a"] * 18),
        target_names=np.array(["b"] * 18),
    )
    with pytest.raises(ValueError, match="expected"):
        load_export(bad)
