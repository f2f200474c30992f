"""rate_gate_curve.md: each run a point at its training trajectories a family, from its own split and mixture;
the rate_gate study's run at the curve's resolution joins the curve's runs, and a store without the curve's study
asks for it."""

import pandas as pd
import pytest

from stewart.reporting import rate_gate_curve
from stewart.reporting.rate_gate_curve import (
    acceleration_table,
    beats_from,
    beats_sentence,
    curve_runs,
    curve_scores,
    group_table,
    per_family,
)
from tests.reporting.conftest import assert_asks_for_its_study


def runs(n_trajectories: dict[str, int]) -> pd.DataFrame:
    """Runs named as `n_trajectories`' keys, each on its trajectories, 84 % in training, over seven families."""
    weights = {f"params.trajectory.weights.{k}": "1.0" for k in range(7)}
    return pd.DataFrame(
        [{"run_id": run, "params.data.n_trajectories": str(n), "params.data.split": "[0.84, 0.08, 0.08]", **weights}
         for run, n in n_trajectories.items()]
    )  # fmt: skip


def scores(ratios: dict[tuple[str, str, str], float], resolution_um=10.0, scoring="steady") -> pd.DataFrame:
    """A suite table: bar / estimator for each (run, family, group)."""
    return pd.DataFrame(
        [{"suite": "generalization", "scoring": scoring, "resolution_um": resolution_um, "run_id": run,
          "family": family, "group": group, "bar / estimator": ratio}
         for (run, family, group), ratio in ratios.items()]
    )  # fmt: skip


def test_a_runs_point_is_its_training_trajectories_a_family_from_its_own_split_and_mixture():
    found = pd.DataFrame(
        {"run_id": ["a", "b"], "params.data.n_trajectories": ["700", "60"],
         "params.data.split": ["[0.8, 0.1, 0.1]"] * 2, "params.trajectory.weights.sine": ["1.0", "1.0"],
         "params.trajectory.weights.chirp": ["1.0", None]}
    )  # fmt: skip
    assert per_family(found).to_dict() == {"a": 280.0, "b": 48.0}
    assert per_family(runs({"big": 8333})).round().to_dict() == {"big": 1000.0}  # the curve's largest point


def test_the_curve_reads_the_steady_state_at_its_resolution_a_row_a_point():
    ratios = {("small", "sine", "acceleration"): 2.0, ("big", "sine", "acceleration"): 8.0}
    table = scores(ratios)
    elsewhere = pd.concat([scores(ratios, resolution_um=1.0), scores(ratios, scoring="from_0.5s")]).assign(
        **{"bar / estimator": 99.0}
    )
    part = curve_scores(pd.concat([table, elsewhere]), runs({"small": 83, "big": 8333}))
    curve = acceleration_table(part)
    assert list(curve.index.round()) == [10.0, 1000.0]
    assert list(curve["sine"]) == [2.0, 8.0]


def test_every_rate_group_is_the_geometric_mean_over_the_families():
    ratios = {("a", "sine", "velocity"): 2.0, ("a", "chirp", "velocity"): 8.0, ("a", "sine", "acceleration"): 3.0}
    table = group_table(curve_scores(scores(ratios), runs({"a": 83})))
    assert table.loc[:, "velocity"].iloc[0] == pytest.approx(4.0)
    assert table.loc[:, "acceleration"].iloc[0] == pytest.approx(3.0)


def curve(ratios: dict[str, list[float]]) -> pd.DataFrame:
    """An acceleration table at 10, 30 and 100 trajectories a family, a column a family."""
    return pd.DataFrame(ratios, index=[10.0, 30.0, 100.0])


def test_the_estimator_beats_sg_from_the_fewest_trajectories_that_win_on_every_family_at_every_larger_point():
    assert beats_from(curve({"sine": [2.0, 3.0, 4.0], "point_to_point": [0.06, 1.5, 1.6]})) == 30.0
    assert beats_from(curve({"sine": [2.0, 0.9, 4.0], "point_to_point": [1.2, 1.5, 1.6]})) == 100.0
    assert beats_from(curve({"sine": [2.0, 3.0, 4.0], "point_to_point": [1.2, 1.5, 1.0]})) is None


def test_the_curves_verdict_names_the_points_below_it_that_lose_and_their_families():
    sentence = beats_sentence(curve({"sine": [0.5, 3.0, 4.0], "point_to_point": [0.06, 0.8, 1.6]}))
    assert sentence.startswith("From 100 trajectories a family on, the estimator beats the bar on every family's")
    assert sentence.endswith("it loses on sine, point_to_point at 10; point_to_point at 30.")
    assert "loses" not in beats_sentence(curve({"sine": [2.0, 3.0, 4.0]}))
    assert "still loses" in beats_sentence(curve({"sine": [2.0, 3.0, 0.5]}))


def test_the_rate_gate_studys_run_at_the_curves_resolution_joins_the_curves_runs(monkeypatch):
    found = {
        "rate_gate_curve": pd.DataFrame({"run_id": ["c"], "tags.study": ["rate_gate_curve"]}),
        "rate_gate": pd.DataFrame(
            {"run_id": ["r1", "r10", "r100"], "tags.study": ["rate_gate"] * 3,
             "params.sensor.resolution_um": ["1.0", "10.0", "100.0"]}
        ),
    }  # fmt: skip
    monkeypatch.setattr(rate_gate_curve, "study_runs", lambda study: found[study])
    assert list(curve_runs()["run_id"]) == ["c", "r10"]
    found["rate_gate"] = pd.DataFrame()
    assert list(curve_runs()["run_id"]) == ["c"]  # a store with the curve's study alone


def test_a_store_without_the_curves_study_asks_for_it(tmp_path, report_store):
    assert_asks_for_its_study("rate-gate-curve", tmp_path / "out", report_store)
    assert not (tmp_path / "out" / "rate_gate_curve.md").exists()


def test_the_report_names_the_sweep_to_run_in_its_error(monkeypatch):
    monkeypatch.setattr(rate_gate_curve, "study_runs", lambda study: pd.DataFrame())
    with pytest.raises(LookupError, match=r"run `stewart-sweep sweeps/rate_gate_curve.yaml`"):
        curve_runs()
