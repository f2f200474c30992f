"""best.md: every RMSE row against a third of the paper's, and what to run when there is no best run."""

import mlflow
import pytest

from stewart.config.compose import compose
from stewart.core.paper import TABLE_7_9
from stewart.deploy.registry import register_champion
from stewart.reporting.best import build_best_report
from stewart.tracking.spec import LoggerSpec
from tests.conftest import copy_of, renamed


def log_best_run(client, experiment, figure, roll_rmse, study=None, activation="silu"):
    """An experiment=best run whose RMSE rows are all 4x better than the paper's, but roll as given."""
    tags = {"experiment_preset": "best"} | ({"study": study} if study else {})
    rid = client.create_run(experiment, tags=tags).info.run_id
    for key, value in {"model.activation": activation, "model.skip": True, "seed": 0}.items():
        client.log_param(rid, key, value)
    for name, (paper, _) in TABLE_7_9.items():
        client.log_metric(rid, f"test/rmse/{name}", roll_rmse if name == "roll" else paper / 4)
        client.log_metric(rid, f"test/rmse_after_warmup/{name}", paper / 5)
    client.log_metric(rid, "test/epochs", 40)
    for name in ("loss_curve.png", "pose.png", "velocity_acceleration.png"):
        client.log_artifact(rid, str(renamed(figure, name)))
    client.set_terminated(rid)
    return rid


def test_best_report_checks_every_row_against_a_third_of_the_paper(sweep_store, capsys):
    client = mlflow.MlflowClient()
    experiment = client.get_experiment_by_name("stewart").experiment_id
    figure = sweep_store / "figure.png"
    best = log_best_run(client, experiment, figure, roll_rmse=0.026 / 2)  # roll only 2x better
    cells = [log_best_run(client, experiment, figure, 0.001, "best_ablation", a) for a in ("tanh", "silu")]
    log_best_run(client, experiment, figure, 0.001, "another_study")  # newer, but started by a sweep
    logger = LoggerSpec.from_config(compose().logger)
    text = build_best_report(sweep_store / "out", logger).read_text()
    assert f"## experiment=best, run {best}" in text
    assert "9 of 10 RMSE rows are at least 3x better" in text
    assert "| roll | 0.013 | 0.0052 | 0.026 | 0.00867 | 2.0 | NO |" in text
    assert "| position | 0.000755 | 0.000604 | 0.00302 | 0.00101 | 4.0 | yes |" in text
    assert "## best_ablation" in text
    for rid in (best, *cells):
        assert rid in text
    assert (sweep_store / "out" / "best_pose.png").exists()
    register_champion(logger, best)  # what stewart-report --best does after writing the report
    assert f"not registered: run {best} has no MLflow model" in capsys.readouterr().out  # made by hand, not train()


def test_best_report_without_a_best_run_says_how_to_make_one(tmp_path, blank_store):
    mlflow.set_tracking_uri(copy_of(blank_store, tmp_path / "empty.db"))
    with pytest.raises(LookupError, match="stewart-train experiment=best"):
        build_best_report(tmp_path / "out", LoggerSpec.from_config(compose().logger))
