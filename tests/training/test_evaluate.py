"""A run scored on a suite: every family × sensor, with NR and the hybrid, in a CSV and in MLflow."""

import io

import mlflow
import numpy as np
import pandas as pd
import pytest

from stewart.commands import evaluate as evaluate_command
from stewart.config.compose import compose
from stewart.training.evaluate import SUITE_COLUMNS, metric_name
from stewart.training.train import train
from tests.conftest import SMALL_PARTS, run_command


def test_a_smoke_run_of_the_suite_writes_the_csv_and_logs_to_the_run(tmp_path, live_store, monkeypatch):
    train(compose(["experiment=smoke", *live_store, f"data.cache_dir={tmp_path / 'cache'}"]))
    run_id = mlflow.search_runs(experiment_names=["stewart"]).run_id.iloc[0]
    tiny = [
        f"suite.families.{f}.trajectories=2" for f in ("sine", "multisine", "chirp", "point_to_point", "smooth_random")
    ]
    run_command(evaluate_command.main, monkeypatch, f"run={run_id}", "suite=generalization", f"out={tmp_path / 'out'}",
                "suite.n_steps=150", *tiny, *SMALL_PARTS, *live_store)  # fmt: skip
    frame = pd.read_csv(tmp_path / "out" / "suite.csv")
    assert tuple(frame.columns) == SUITE_COLUMNS
    assert len(frame) == 4 * 5 * 4 * 19  # estimators × families × sensors × (18 channels + position)
    assert set(frame.estimator) == {"model", "newton_raphson", "newton_raphson_filter", "hybrid"}
    assert frame[["rmse", "max_error"]].notna().all().all()
    assert set(frame.sensor) == {"ideal", "encoder_1um", "encoder_10um", "encoder_100um"}
    newton = frame[(frame.estimator == "newton_raphson") & (frame.channel == "position")].set_index(
        ["sensor", "family"]
    )
    assert (newton.loc["ideal"].rmse < 1e-5).all()  # NR tracking from the true first pose is exact on every family
    assert (newton.loc["encoder_100um"].rmse > newton.loc["encoder_1um"].rmse).all()  # a coarser encoder costs pose
    logged = mlflow.MlflowClient().get_run(run_id).data.metrics
    for estimator in ("model", "newton_raphson", "newton_raphson_filter", "hybrid"):
        for metric in ("rmse", "rmse_after_warmup", "max_error"):
            assert metric_name(estimator, "chirp", "ideal", metric, "x") in logged
    assert "suite/chirp/ideal/rmse/x" in logged
    row = frame[(frame.estimator == "model") & (frame.family == "chirp") & (frame.channel == "x")].iloc[0]
    assert logged["suite/chirp/ideal/rmse/x"] == pytest.approx(row.rmse)
    assert mlflow.artifacts.load_text(f"runs:/{run_id}/suite/generalization/suite.csv").startswith("estimator,")


def test_a_filter_run_is_scored_beside_nr_sg_and_the_fir_fitted_on_each_family(store, monkeypatch):
    train(compose(["experiment=smoke", "model=fir", "model.window=9", "sensor=encoder", *store]))
    run_id = mlflow.search_runs(experiment_names=["stewart"]).run_id.iloc[0]
    families = ("sine", "multisine", "chirp", "point_to_point", "smooth_random")
    only_10um = [f"~suite.sensors.{s}" for s in ("ideal", "encoder_1um", "encoder_100um")]
    tiny = [f"suite.families.{f}.trajectories=2" for f in families]
    logger = [o for o in store if o.startswith("logger.")]
    run_command(evaluate_command.main, monkeypatch, f"run={run_id}", "suite=generalization", "suite.n_steps=150",
                *tiny, *SMALL_PARTS, *only_10um, *logger)  # fmt: skip
    logged = mlflow.MlflowClient().get_run(run_id).data.metrics
    frame = pd.read_csv(io.StringIO(mlflow.artifacts.load_text(f"runs:/{run_id}/suite/generalization/suite.csv")))
    estimators = {
        "newton_raphson",
        "newton_raphson_filter",
        "newton_raphson_learned_filter",
        "newton_raphson_fir_oracle",
    }
    assert set(frame.estimator) == estimators
    assert set(frame.sensor) == {"encoder_10um"}
    row = frame[
        (frame.estimator == "newton_raphson_learned_filter") & (frame.family == "chirp") & (frame.channel == "ax")
    ]
    key = metric_name("newton_raphson_learned_filter", "chirp", "encoder_10um", "rmse_after_warmup", "ax")
    assert logged[key] == pytest.approx(row.rmse_after_warmup.iloc[0])
    pose = frame[frame.channel == "position"].pivot_table(index="family", columns="estimator", values="rmse")
    np.testing.assert_allclose(pose["newton_raphson_learned_filter"], pose["newton_raphson"])  # the pose is NR's


def test_a_filter_run_without_a_suite_is_told_to_give_one(store, monkeypatch):
    train(compose(["experiment=smoke", "model=fir", "model.window=9", "sensor=encoder", *store]))
    run_id = mlflow.search_runs(experiment_names=["stewart"]).run_id.iloc[0]
    logger = [o for o in store if o.startswith("logger.")]
    with pytest.raises(SystemExit) as exit_info:
        run_command(evaluate_command.main, monkeypatch, f"run={run_id}", *logger)
    assert exit_info.value.code == 2
