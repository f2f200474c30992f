"""`model=fir`: a causal filter after NR, fitted into an MLflow run beside NR + a tuned Savitzky-Golay filter."""

import mlflow
import numpy as np
import pytest

from stewart.config.compose import compose
from stewart.config.schemas import RunSpec
from stewart.core import channels
from stewart.data.dataset import build_dataset
from stewart.model.checkpoints import load_model
from stewart.model.pose_filters import GatedFIRFilter, PoseLSTMFilter
from stewart.solvers.learned_filter import LearnedFilterFK
from stewart.tracking.spec import LoggerSpec
from stewart.training.filter_data import nr_poses, split_scale
from stewart.training.train import train

FIR = ["experiment=smoke", "model=fir", "model.window=9", "sensor=encoder", "sensor.window=9"]


def test_a_filter_run_logs_its_filter_and_the_savgol_bar_beside_it(store):
    cfg = compose([*FIR, *store])
    metrics = train(cfg).metrics
    logger = LoggerSpec.from_config(cfg.logger)
    run = mlflow.search_runs(experiment_names=["stewart"]).iloc[0]
    assert run["params.model.name"] == "fir"
    for key in (
        "test/rmse_after_warmup/ax",
        "test/bar/rmse_after_warmup/ax",
        "test/bar_over_filter/acceleration",
    ):
        assert key in metrics
        assert run[f"metrics.{key}"] == pytest.approx(metrics[key])
    assert "test/median_epoch_time_s" not in metrics  # fitted in closed form: no epochs
    fk = LearnedFilterFK.load(str(run.run_id), logger)
    assert fk.filter.window == 9
    spec = RunSpec.from_config(cfg)
    fk.check_dt(spec.data.dt)
    dataset = build_dataset(spec.platform, spec.trajectory, spec.data, spec.seed)
    poses, truth = nr_poses(spec, dataset, "test", epoch=None)
    skip = spec.eval.first_step(channels.RATE.start, spec.data.dt)
    ax = channels.TARGET_NAMES.index("ax") - channels.ACCELERATION.start
    error = fk.filter.apply(poses)[1][:, skip:, ax] - truth[:, skip:, channels.TARGET_NAMES.index("ax")]
    assert np.sqrt(np.mean(error**2)) == pytest.approx(metrics["test/rmse_after_warmup/ax"], rel=1e-6)
    with pytest.raises(ValueError, match=r"fitted a causal filter .*not a pose network"):
        load_model(str(run.run_id), logger)


def test_a_network_run_is_not_a_filter_run(store):
    cfg = compose(["experiment=smoke", *store])
    train(cfg)
    run_id = mlflow.search_runs(experiment_names=["stewart"]).run_id.iloc[0]
    with pytest.raises(ValueError, match="trained a pose network"):
        LearnedFilterFK.load(run_id, LoggerSpec.from_config(cfg.logger))


@pytest.mark.parametrize(
    ("overrides", "message"),
    [
        (["model.window=60"], r"model.window \(60\) is longer than the data"),
        (["model.window=1"], "model.window must be an integer ≥ 2"),
        (["model=lstm", "model.window=9"], r"model\.window: no such key in a LSTMSpec"),
        (["model=pose_lstm", "model.window=9"], r"model\.window: no such key in a PoseLSTMSpec"),
        (["model.name=kalman"], "model.name must be one of"),
    ],
)
def test_a_bad_window_names_the_key(store, overrides, message):
    with pytest.raises(ValueError, match=message):
        train(compose([*FIR, *store, *overrides]))


@pytest.mark.parametrize(
    ("learner", "kind"),
    [(["model=gated_fir", "model.window=20"], GatedFIRFilter), (["model=pose_lstm"], PoseLSTMFilter)],
)
def test_a_learned_filter_trains_with_lightning_into_a_run_with_its_checkpoint_and_figures(store, learner, kind):
    cfg = compose(["experiment=smoke", *learner, "sensor=encoder", "sensor.window=9", *store, "eval.figures=true"])
    metrics = train(cfg).metrics
    run = mlflow.search_runs(experiment_names=["stewart"]).iloc[0]
    artifacts = {a.path for a in mlflow.MlflowClient().list_artifacts(run.run_id)}
    assert {"checkpoints", "filter", "loss_curve.png", "velocity_acceleration.png", "metrics.json"} <= artifacts
    assert len(mlflow.MlflowClient().get_metric_history(run.run_id, "val/loss")) >= 2
    fk = LearnedFilterFK.load(str(run.run_id), LoggerSpec.from_config(cfg.logger))
    assert isinstance(fk.filter, kind)
    assert metrics["model/parameters"] == sum(p.numel() for p in fk.filter.net.parameters())
    epochs = mlflow.MlflowClient().get_metric_history(run.run_id, "epoch_time_s")
    assert metrics["test/median_epoch_time_s"] == pytest.approx(np.median([m.value for m in epochs]))
    spec = RunSpec.from_config(cfg)
    poses, truth = nr_poses(spec, build_dataset(spec.platform, spec.trajectory, spec.data, spec.seed), "test", None)
    skip = spec.eval.first_step(channels.RATE.start, spec.data.dt)
    error = fk.filter.apply(poses)[0][:, skip:, 0] - truth[:, skip:, channels.TARGET_NAMES.index("vx")]
    assert np.sqrt(np.mean(error**2)) == pytest.approx(metrics["test/rmse_after_warmup/vx"], rel=1e-5)


def test_each_family_of_a_mixture_weighs_alike_in_the_loss(store):
    spec = RunSpec.from_config(compose(["experiment=smoke", "trajectory=mixture", "data.n_steps=400", *store]))
    dataset = build_dataset(spec.platform, spec.trajectory, spec.data, spec.seed)
    _, truth = nr_poses(spec, dataset, "train", epoch=0)
    scale = split_scale(dataset, "train", truth)
    member = dataset.parameters.arrays["member"][dataset.splits["train"]]
    for family in np.unique(member):
        rows = member == family
        relative = truth[rows][..., 6:18] / scale[rows][:, None]
        np.testing.assert_allclose(np.sqrt(np.mean(relative**2, axis=(0, 1))), 1.0, rtol=1e-6)
