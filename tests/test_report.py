"""The report: Tables 3, 4 and 7-9 from MLflow runs, the paper beside, provenance, reproducible bytes."""

import mlflow
import numpy as np
import pandas as pd
import pytest

from stewart.data import TARGET_NAMES
from stewart.paper import TABLE_7_9
from stewart.report import build_best_report, build_report, mean_sd, table_3
from stewart.report import main as report_main
from stewart.report import study_runs as find_runs
from stewart.settings import compose
from stewart.tracking import LoggerSpec


@pytest.fixture
def store(tmp_path):
    """A store holding a parent and child runs as stewart-sweep leaves them, without training anything."""
    mlflow.set_tracking_uri(f"sqlite:///{tmp_path / 'mlflow.db'}")
    experiment = mlflow.create_experiment("stewart", artifact_location=(tmp_path / "art").as_uri())
    client = mlflow.MlflowClient()
    figure = tmp_path / "figure.png"
    figure.write_bytes(b"\x89PNG fake")
    for study, cells in (("ablation_arch", [(1, 32), (3, 32)]), ("ablation_loss", [(3, 32)])):
        parent = client.create_run(experiment, tags={"study": study, "experiment_preset": "sweep"})
        client.set_terminated(parent.info.run_id)
        for layers, units in cells:
            for seed in (0, 1):
                for scheme in ("B",) if study == "ablation_arch" else ("A", "B"):
                    run = client.create_run(
                        experiment,
                        tags={"study": study, "experiment_preset": "paper", "mlflow.parentRunId": parent.info.run_id},
                    )
                    rid = run.info.run_id
                    weights = compose([f"loss={scheme}"]).loss
                    params = {"model.num_layers": layers, "model.hidden_size": units, "seed": seed}
                    params |= {f"loss.{key}": value for key, value in weights.items()}
                    for key, value in params.items():
                        client.log_param(rid, key, value)
                    scale = layers * (1 + seed)
                    metrics = {
                        "val/best_loss": 1e-3 * scale,
                        "test/mse/pose": 1e-5 * scale,
                        "test/mse/velocity": 2e-5 * scale,
                        "test/mse/acceleration": 3e-5 * scale,
                        "test/median_epoch_time_s": 0.4,
                        **{f"test/rmse/{c}": 0.001 for c in (*TARGET_NAMES, "position")},
                        **{f"test/max_error/{c}": 0.002 for c in (*TARGET_NAMES, "position")},
                    }
                    for step in range(3):
                        client.log_metric(rid, "val/loss", 1e-2 / (step + 1), step=20 * step)
                        client.log_metric(rid, "epoch", 6 * step, step=20 * step)
                    for key, value in metrics.items():
                        client.log_metric(rid, key, value)
                    for name in ("loss_curve.png", "pose.png", "velocity_acceleration.png"):
                        client.log_artifact(rid, str(figure))
                        client.log_artifact(rid, str(_renamed(figure, name)))
                    client.set_terminated(rid)
    return tmp_path


def _renamed(path, name):
    target = path.with_name(name)
    target.write_bytes(path.read_bytes())
    return target


def test_mean_and_sample_sd_over_seeds():
    assert mean_sd(pd.Series([1.0, 3.0])) == "2 ± 1.4"
    assert mean_sd(pd.Series([5e-6])) == "5e-06"


def test_only_child_runs_count(store):
    assert len(find_runs("ablation_arch")) == 4
    assert len(find_runs("ablation_loss")) == 4


def test_table_3_aggregates_seeds_and_sets_the_paper_beside(store):
    t3 = table_3(find_runs("ablation_arch"))
    assert list(t3[["layers", "units"]].itertuples(index=False, name=None)) == [(1, 32), (3, 32)]
    one = t3.iloc[0]
    assert one["seeds"] == 2
    assert one["val loss (normalised)"] == "0.0015 ± 0.00071"  # 1e-3 and 2e-3
    assert one["paper val MSE"] == "8.56e-05"
    assert t3.iloc[1]["paper s/epoch (GPU)"] == "1.05"


def test_report_has_provenance_tables_figures_and_is_reproducible(store):
    first = build_report(["ablation_arch", "ablation_loss"], store / "out1")
    second = build_report(["ablation_arch", "ablation_loss"], store / "out2")
    text = first.read_text()
    for needle in (
        "- date: ",
        "- machine: ",
        "- git commit: ",
        "- studies: ablation_arch (4 runs)",
        "- MLflow run ids: ",
    ):
        assert needle in text
    for name in find_runs("ablation_arch")["run_id"]:
        assert name in text
    assert "## Table 3" in text
    assert "## Table 4" in text
    assert "## Tables 7–9" in text
    assert "| position | 0.001 | 0.00302 |" in text
    assert "| A | 1 : 0.1 : 0.01 | 2 |" in text  # the weights the runs logged
    files = sorted(p.name for p in first.parent.iterdir())
    assert {"table3.csv", "table4.csv", "tables_7_9.csv", "mse_vs_layers.png", "reference_pose.png"} <= set(files)
    for name in files:
        a, b = (first.parent / name).read_bytes(), (second.parent / name).read_bytes()
        if name == "ablations.md":
            a, b = (b"\n".join(x for x in t.splitlines() if not x.startswith(b"- date:")) for t in (a, b))
        assert a == b, name


def test_a_logger_override_picks_the_store_the_report_reads(store, monkeypatch):
    monkeypatch.delenv("MLFLOW_TRACKING_URI", raising=False)
    uri = f"sqlite:///{store / 'mlflow.db'}"
    mlflow.set_tracking_uri(f"sqlite:///{store / 'elsewhere.db'}")  # not the store the override names
    report_main(["--study", "ablation_loss", "--out", str(store / "out"), f"logger.tracking_uri={uri}"])
    text = (store / "out" / "ablations.md").read_text()
    assert f"- tracking uri: {uri}" in text
    assert "- studies: ablation_loss (4 runs)" in text


def test_a_store_without_the_studies_says_so(tmp_path):
    mlflow.set_tracking_uri(f"sqlite:///{tmp_path / 'empty.db'}")
    text = build_report(["ablation_arch"], tmp_path / "out").read_text()
    assert "No finished runs" in text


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
        client.log_artifact(rid, str(_renamed(figure, name)))
    client.set_terminated(rid)
    return rid


def test_best_report_checks_every_row_against_a_third_of_the_paper(store, capsys):
    client = mlflow.MlflowClient()
    experiment = client.get_experiment_by_name("stewart").experiment_id
    figure = store / "figure.png"
    best = log_best_run(client, experiment, figure, roll_rmse=0.026 / 2)  # roll only 2x better
    cells = [log_best_run(client, experiment, figure, 0.001, "best_ablation", a) for a in ("tanh", "silu")]
    log_best_run(client, experiment, figure, 0.001, "another_study")  # newer, but started by a sweep
    text = build_best_report(store / "out", LoggerSpec.from_config(compose().logger)).read_text()
    assert f"## experiment=best, run {best}" in text
    assert "9 of 10 RMSE rows are at least 3x better" in text
    assert "| roll | 0.013 | 0.0052 | 0.026 | 0.00867 | 2.0 | NO |" in text
    assert "| position | 0.000755 | 0.000604 | 0.00302 | 0.00101 | 4.0 | yes |" in text
    assert "## best_ablation" in text
    for rid in (best, *cells):
        assert rid in text
    assert (store / "out" / "best_pose.png").exists()
    assert f"not registered: run {best} has no MLflow model" in capsys.readouterr().out  # made by hand, not train()


def test_best_report_without_a_best_run_says_how_to_make_one(tmp_path):
    mlflow.set_tracking_uri(f"sqlite:///{tmp_path / 'empty.db'}")
    with pytest.raises(LookupError, match="stewart-train experiment=best"):
        build_best_report(tmp_path / "out", LoggerSpec.from_config(compose().logger))


def test_runs_of_an_older_metric_layout_are_named_not_a_traceback(tmp_path, capsys):
    uri = f"sqlite:///{tmp_path / 'old.db'}"
    mlflow.set_tracking_uri(uri)
    client = mlflow.MlflowClient()
    experiment = client.create_experiment("stewart", artifact_location=(tmp_path / "art").as_uri())
    old = client.create_run(experiment, tags={"study": "ablation_loss", "experiment_preset": "paper"}).info.run_id
    client.log_param(old, "loss.name", "B")
    client.log_metric(old, "test/mse_pose", 1e-5)  # the metric's name before test/mse/<group>
    client.set_terminated(old)
    with pytest.raises(ValueError, match=f"Table 4 needs 'test/mse/pose', which run\\(s\\) {old} lack"):
        build_report(["ablation_loss"], tmp_path / "out")
    with pytest.raises(SystemExit) as exit_info:
        report_main(["--study", "ablation_loss", "--out", str(tmp_path / "out"), "--tracking-uri", uri])
    assert exit_info.value.code == 2
    assert "older version of stewart" in capsys.readouterr().err
    assert not (tmp_path / "out").exists()  # nothing half-written


def test_the_generalization_report_sets_every_model_beside_nr_on_every_family(tmp_path, monkeypatch):
    from stewart.evaluate import log_suite, score_suite
    from stewart.model import load_model
    from stewart.settings import EvaluateSpec
    from stewart.train import train

    monkeypatch.delenv("MLFLOW_TRACKING_URI", raising=False)
    store = [f"logger.tracking_uri=sqlite:///{tmp_path / 'mlflow.db'}", f"logger.artifact_location={tmp_path / 'a'}"]
    tiny = [
        f"suite.families.{f}.trajectories=2" for f in ("sine", "multisine", "chirp", "point_to_point", "smooth_random")
    ]
    tiny += ["~suite.sensors.encoder_1um", "~suite.sensors.encoder_100um"]  # the report reads the ideal sensor
    logger = LoggerSpec.from_config(compose(store).logger)
    encoder = ["sensor=encoder", "sensor.window=9", "data.inputs=lengths"]
    presets = {"encoder_lstm_lengths": encoder, "paper": [], "best": [], "mixture": []}
    for preset, extra in presets.items():  # smoke models standing in for the presets
        cache = f"data.cache_dir={tmp_path / 'cache'}"
        train(compose(["experiment=smoke", f"preset={preset}", *extra, *store, cache]))
        run_id = mlflow.search_runs(experiment_names=["stewart"], order_by=["start_time DESC"]).run_id.iloc[0]
        spec = EvaluateSpec.from_config(
            compose([f"run={run_id}", "suite=generalization", "suite.n_steps=150", *tiny, *store], "evaluate")
        )
        log_suite(spec, score_suite(load_model(run_id, logger), spec.suite, spec.eval))
    report_main(["--generalization", "--out", str(tmp_path / "out"), *store])
    text = (tmp_path / "out" / "generalization.md").read_text()
    for needle in (
        "- git commit: ",
        "- suite: generalization: sine (2 × 150 steps, seed 1001)",
        "## Goal G1",
        "G1 is ",
    ):
        assert needle in text
    for heading in ("position RMSE (m)", "attitude RMSE (deg)", "velocity RMSE (m/s)", "acceleration RMSE (m/s²)"):
        assert f"## {heading}" in text
    models = "| encoder LSTM on lengths | paper LSTM | best MLP | mixture MLP | Newton-Raphson | NR + filter |"
    assert f"| family {models} hybrid (mixture MLP + NR) |" in text
    assert "## Sensors: the sine family read through each sensor model" in text
    assert f"| sensor {models} hybrid (encoder LSTM on lengths + NR) |" in text
    assert "| encoder_10um |" in text
    assert "exact legs are off their design" in text  # the encoder model's headline scores are marked
    assert "## Goals G2 and G3" in text
    assert text.count("| 10 | ") == 2  # G2: velocity and acceleration at the one encoder left
    assert "G2 is " in text
    assert "G3, the encoder LSTM on lengths the best acceleration estimator at encoder_10um" in text
    assert (tmp_path / "out" / "generalization_resolution.png").is_file()
    ratios = pd.read_csv(tmp_path / "out" / "generalization_ratios.csv")
    mixture = mlflow.search_runs(experiment_names=["stewart"], filter_string="tags.experiment_preset = 'mixture'")
    chirp_x = ratios[(ratios.preset == "mixture") & (ratios.family == "chirp")].iloc[0]
    run = mixture.iloc[0]
    assert chirp_x["position"] == pytest.approx(
        run["metrics.suite/chirp/ideal/rmse/position"] / run["metrics.test/rmse/position"]
    )
    assert (tmp_path / "out" / "generalization_traces.png").stat().st_size > 10_000


def test_the_data_scale_report_fits_each_models_curve_and_weighs_its_cost(tmp_path, monkeypatch):
    from stewart.sweep import SweepSpec, run_sweep

    monkeypatch.delenv("MLFLOW_TRACKING_URI", raising=False)
    store = [
        f"logger.tracking_uri=sqlite:///{tmp_path / 'mlflow.db'}",
        f"logger.artifact_location={tmp_path / 'a'}",
        f"data.cache_dir={tmp_path / 'cache'}",
    ]
    out = tmp_path / "out"
    with pytest.raises(SystemExit) as exit_info:
        report_main(["--data-scale", "--out", str(out), *store])
    assert exit_info.value.code == 2  # no study yet: says which sweep to run
    smoke = ("experiment=smoke", "trainer.max_steps=6", "trainer.max_epochs=100", "trainer.val_every_n_steps=3")
    spec = SweepSpec(
        study="data_scale",
        sampler="grid",
        metric="val/mse/pose",
        space={"model": ["mlp", "lstm"], "data.n_trajectories": [12, 24]},
        seeds=(0, 1),
        overrides=smoke,
    )
    run_sweep(spec, f"sqlite:///{tmp_path / 'optuna.db'}", extra=store)
    report_main(["--data-scale", "--out", str(out), *store])
    text = (out / "data_scale.md").read_text()
    summary = pd.read_csv(out / "data_scale.csv")
    assert len(summary) == 2 * 2 * 4  # model × size × quantity
    assert set(summary["seeds"]) == {2}
    runs = find_runs("data_scale")
    assert len(runs) == 8
    assert "8 of its 8 grid points have finished runs in this store." in text
    lstm_small = runs[(runs["params.model.name"] == "lstm") & (runs["params.data.n_trajectories"] == "12")]
    position = summary[(summary.model == "lstm") & (summary.trajectories == 12) & (summary.quantity == "position")]
    assert position["mean"].iloc[0] == pytest.approx(lstm_small["metrics.test/rmse/position"].mean(), rel=1e-5)
    attitude = summary[(summary.model == "mlp") & (summary.quantity == "attitude")].sort_values("trajectories")
    slope = np.polyfit(np.log10([12, 24]), np.log10(attitude["mean"]), 1)[0]
    assert attitude_slope(text, "mlp") == f"{slope:.2f}"
    for needle in ("## data_scale:", "![data_scale](data_scale.png)", "**Conclusion.** The LSTM", "step latency"):
        assert needle in text
    header = dict(line[2:].split(": ", 1) for line in text.splitlines() if line.startswith("- ") and ": " in line)
    assert header["presets"] == "smoke"  # a smoke study says so
    assert "trainer.max_steps=6" in header["overrides every run shares"].split()
    assert {"data.n_trajectories", "model.name", "seed"} <= set(header["overrides that differ across runs"].split(", "))
    for run_id in runs.run_id:
        assert run_id in text
    assert (out / "data_scale.png").is_file()


def attitude_slope(text: str, model: str) -> str:
    """The attitude cell of a model's row in the report's slope table (the table whose rows have 5 cells)."""
    rows = [line.strip("| ").split(" | ") for line in text.splitlines() if line.startswith(f"| {model} | ")]
    return next(cells[2] for cells in rows if len(cells) == 5)
