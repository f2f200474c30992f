"""nr_filter.md: a smoke run of the filter studies writes the report's table, figure, costs and G3; G2 is
judged per family against its goal from the suite's scores."""

import math

import pandas as pd
import pytest

from stewart.commands.report import main as report_main
from stewart.config.compose import compose
from stewart.reporting.nr_filter import G2_GOALS, g2_table, preset_check
from stewart.tracking.queries import study_runs
from stewart.training.evaluate import metric_name
from stewart.training.filter import RATE_GROUPS
from tests.reporting.conftest import assert_asks_for_its_study

SMOKE = ("experiment=smoke", "sensor=encoder", "sensor.window=9")


@pytest.mark.slow
def test_a_smoke_run_of_the_filter_studies_writes_the_report_section(tmp_path, report_store):
    from stewart.study.spec import SweepSpec
    from stewart.study.sweep import run_sweep

    store = report_store
    out = tmp_path / "out"
    assert_asks_for_its_study("nr-filter", out, store)  # no study yet
    optuna = f"sqlite:///{tmp_path / 'optuna.db'}"
    metric = "test/rmse_after_warmup/acceleration"
    windows = SweepSpec(
        study="nr_filter",
        sampler="grid",
        metric=metric,
        space={"model": ["fir", "gated_fir"], "model.window": [9, 20]},
        overrides=SMOKE,
    )
    lstm = SweepSpec(
        study="nr_filter_lstm", sampler="grid", metric=metric, space={"model": ["pose_lstm"]}, overrides=SMOKE
    )
    for spec in (windows, lstm):
        run_sweep(spec, optuna, extra=store)
    report_main(["nr-filter", "--out", str(out), *store])
    text = (out / "nr_filter.md").read_text()
    points = pd.read_csv(out / "nr_filter.csv")
    assert len(points) == 5
    runs = pd.concat([study_runs("nr_filter"), study_runs("nr_filter_lstm")]).set_index("run_id")
    for _, point in points.iterrows():
        assert point["acceleration"] == pytest.approx(float(runs.loc[point["run_id"], f"metrics.{metric}"]), rel=1e-5)
    for needle in (
        "## The study",
        "![window](nr_filter_window.png)",
        "## Cost",
        "onnxruntime",
        "the pose LSTM's acceleration RMSE is",
        "G2 needs the nr_filter_resolution runs",
        "The cost goal needs the nr_filter_resolution study",
        "**Conclusion, in distribution.**",
    ):
        assert needle in text
    for run_id in points["run_id"]:
        assert run_id in text
    assert text.count("| gated_fir |") == 2
    assert (out / "nr_filter_window.png").is_file()


def test_g2_holds_a_family_to_its_own_goal_and_names_the_oracle_beside_it():
    # NR + SG's RMSE 1.0 on every channel; the filter's makes the ratio 3.1 on sine, 1.4 on chirp (acceleration)
    learned = {"sine": 1 / 3.1, "chirp": 1 / 1.4}
    scores = {"params.sensor.resolution_um": "10.0"}
    for family in ("sine", "chirp"):
        for channel in (c for names in RATE_GROUPS.values() for c in names):
            for estimator, value in (
                ("newton_raphson_filter", 1.0),
                ("newton_raphson_learned_filter", learned[family]),
                ("newton_raphson_fir_oracle", 0.1),
            ):
                name = metric_name(estimator, family, "encoder_10um", "rmse_after_warmup", channel)
                scores[f"metrics.{name}"] = value
    table = g2_table(pd.DataFrame([scores]), ["sine", "chirp"], [("encoder_10um", 10.0)]).set_index("quantity")
    assert list(table.index) == list(G2_GOALS)
    assert table.loc["acceleration", "sine"] == "3.10 (≥ 3; oracle 10.00)"
    assert table.loc["acceleration", "chirp"] == "1.40 (≥ 1.5; oracle 10.00)"
    assert table.loc["acceleration", "G2"] == "NOT met"  # chirp misses its 1.5
    assert table.loc["velocity", "G2"] == "met"  # 3.1 ≥ 2 on sine, 1.4 ≥ 1 on chirp
    assert not math.isnan(table["resolution_um"].iloc[0])


def test_the_conclusion_says_whether_the_preset_trains_the_window_studys_best_on_the_mixture():
    model = compose(["experiment=nr_filter"]).model
    point = {"study": "nr_filter", "process": "mixture", "resolution_um": 10.0}
    rows = [
        point | {"learner": model.name, "window": float(model.window), "acceleration": 1.0},
        point | {"learner": "fir", "window": 501.0, "acceleration": 2.0},
        point | {"learner": "pose_lstm", "window": math.nan, "acceleration": 0.1, "study": "nr_filter_lstm"},
    ]
    assert preset_check(pd.DataFrame(rows)).endswith(f"trains {model.name}, W = {model.window}: the study's best.\n")
    rows[1]["acceleration"] = 0.5
    assert "not the study's best (fir, W = 501)" in preset_check(pd.DataFrame(rows))
    assert "no mixture run" in preset_check(pd.DataFrame(rows).assign(process="sine"))
