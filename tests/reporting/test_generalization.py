"""generalization.md: every model beside NR on every family and sensor, goals G1, G2 and G3 as the metrics say, and
the learned causal filter after NR beside them with its own goals."""

import mlflow
import pandas as pd
import pytest

from stewart.commands.report import main as report_main
from stewart.config.compose import compose
from stewart.core.paper import TABLE_7_9
from stewart.reporting.nr_filter import G2_GOALS
from stewart.tracking.spec import LoggerSpec
from tests.conftest import NO_FIGURES, SMALL_PARTS, copy_of


def test_the_generalization_report_sets_every_model_beside_nr_on_every_family(tmp_path, monkeypatch, blank_store):
    from stewart.config.schemas import EvaluateSpec
    from stewart.model.checkpoints import load_model
    from stewart.training.evaluate import log_suite, score_suite
    from stewart.training.train import train

    monkeypatch.delenv("MLFLOW_TRACKING_URI", raising=False)
    store = [
        f"logger.tracking_uri={copy_of(blank_store, tmp_path / 'mlflow.db')}",
        f"logger.artifact_location={tmp_path / 'a'}",
        NO_FIGURES,
    ]
    tiny = [
        f"suite.families.{f}.trajectories=2" for f in ("sine", "multisine", "chirp", "point_to_point", "smooth_random")
    ]
    tiny += ["~suite.sensors.encoder_1um", "~suite.sensors.encoder_100um"]  # the report reads the ideal sensor
    tiny += SMALL_PARTS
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
    from stewart.solvers.learned_filter import LearnedFilterFK
    from stewart.study.spec import SweepSpec
    from stewart.study.sweep import run_sweep

    fir = ("experiment=smoke", "preset=nr_filter", "sensor=encoder", "sensor.window=9", "model=fir", "model.window=9")
    studies = {"nr_filter": {"model.window": [9]}, "nr_filter_resolution": {"sensor.resolution_um": [10]}}
    for study, space in studies.items():
        spec = SweepSpec(study, "grid", "test/rmse_after_warmup/acceleration", space=space, overrides=fir)
        run_sweep(spec, f"sqlite:///{tmp_path / 'o.db'}", extra=store)
    filter_run = mlflow.search_runs(experiment_names=["stewart"], filter_string="tags.study = 'nr_filter_resolution'")
    filter_run_id = str(filter_run.run_id.iloc[0])
    spec = EvaluateSpec.from_config(
        compose([f"run={filter_run_id}", "suite=generalization", "suite.n_steps=150", *tiny, *store], "evaluate")
    )
    log_suite(spec, score_suite(LearnedFilterFK.load(filter_run_id, logger), spec.suite, spec.eval))
    report_main(["generalization", "--out", str(tmp_path / "out"), *store])
    text = (tmp_path / "out" / "generalization.md").read_text()
    for needle in (
        "- git commit: ",
        "- suite: generalization: sine (2 × 150 steps, seed 1001)",
        "## Goal G1",
    ):
        assert needle in text
    # G1 from the mixture run's own metrics: its worst suite RMSE / test RMSE, and the paper / ours on sine
    mixture_run = mlflow.search_runs(
        experiment_names=["stewart"], filter_string="tags.experiment_preset = 'mixture'"
    ).iloc[0]
    families = ("sine", "multisine", "chirp", "point_to_point", "smooth_random")
    worst = max(
        float(mixture_run[f"metrics.suite/{f}/ideal/rmse/{c}"]) / float(mixture_run[f"metrics.test/rmse/{c}"])
        for f in families
        for c in TABLE_7_9
    )
    sine = min(paper / float(mixture_run[f"metrics.suite/sine/ideal/rmse/{c}"]) for c, (paper, _) in TABLE_7_9.items())
    assert f"worst ratio {worst:.2f}" in text
    assert f"worst {sine:.1f}x" in text
    assert f"G1 is {'met' if worst <= 2 and sine >= 3 else 'NOT met'}." in text
    for heading in ("position RMSE (m)", "attitude RMSE (deg)", "velocity RMSE (m/s)", "acceleration RMSE (m/s²)"):
        assert f"## {heading}" in text
    models = "| encoder LSTM on lengths | paper LSTM | best MLP | mixture MLP | Newton-Raphson | NR + filter |"
    assert f"| family {models} hybrid (mixture MLP + NR) |" in text
    assert "## Sensors: the sine family read through each sensor model" in text
    learned_filter = "NR + learned filter (experiment=nr_filter, 10 µm)"
    assert f"| sensor {models} hybrid (encoder LSTM on lengths + NR) | {learned_filter} |" in text
    assert "| encoder_10um |" in text
    assert "exact legs are off their design" in text  # the encoder model's headline scores are marked
    assert "## Goals G2 and G3 as first set" in text
    first_set, filter_part = text.split("## The learned causal filter after NR")
    assert first_set.count("| 10 | ") == 2  # G2: velocity and acceleration at the one encoder left
    g2_rows = [line for line in first_set.splitlines() if line.startswith("| 10 | ")]
    verdicts = [row.strip("| ").split(" | ")[-1] for row in g2_rows]
    assert set(verdicts) <= {"met", "NOT met"}
    assert f"G2 as first set is {'met' if verdicts == ['met', 'met'] else 'NOT met'}." in text
    assert "![window](nr_filter_window.png)" in filter_part
    raised = [line for line in filter_part.splitlines() if line.startswith("| 10")]
    assert [row.split(" | ")[1] for row in raised] == list(G2_GOALS)
    assert "G2 is met." in filter_part or "G2 is NOT met." in filter_part
    assert "G3 needs the nr_filter and nr_filter_lstm studies" in filter_part
    for row in g2_rows:  # filter / learned is the ratio of the row's two RMSE cells
        cells = row.strip("| ").split(" | ")
        assert float(cells[5]) == pytest.approx(float(cells[4]) / float(cells[3]), rel=2e-2)
    assert "G3 as first set, the encoder LSTM on lengths the best acceleration estimator at encoder_10um" in text
    assert (tmp_path / "out" / "generalization_resolution.png").is_file()
    ratios = pd.read_csv(tmp_path / "out" / "generalization_ratios.csv")
    mixture = mlflow.search_runs(experiment_names=["stewart"], filter_string="tags.experiment_preset = 'mixture'")
    chirp_x = ratios[(ratios.preset == "mixture") & (ratios.family == "chirp")].iloc[0]
    run = mixture.iloc[0]
    assert chirp_x["position"] == pytest.approx(
        run["metrics.suite/chirp/ideal/rmse/position"] / run["metrics.test/rmse/position"]
    )
    assert (tmp_path / "out" / "generalization_traces.png").stat().st_size > 10_000
