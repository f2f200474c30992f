"""rate_gate.md's goals from a suite table: G2's bar per family and group, met only where every family meets it;
motion beyond the families against its own bar; the stretch goal against the oracle; G3 as the fixed-memory gate's
error over the recurrent gate's."""

import dataclasses

import numpy as np
import pandas as pd

from stewart.deploy.shipped import shipped_estimator
from stewart.reporting import rate_gate, rate_gate_g3, rate_gate_seeds
from stewart.reporting.rate_gate import beyond_table, stretch_text
from stewart.reporting.rate_gate_g3 import g3_section, g3_seeds, g3_seeds_section, g3_table
from stewart.reporting.rate_gate_goals import g2_table, goal
from stewart.reporting.rate_gate_sealed import sealed_section, worst_seeds
from stewart.reporting.rate_gate_seeds import seed_goals, seeds_section

FAMILIES = ("sine", "multisine", "chirp", "point_to_point", "smooth_random")


def scores(ratio: dict[str, float], suite="generalization", scoring="steady") -> pd.DataFrame:
    """A suite table whose acceleration ratio per family is `ratio` (the bar's RMSE 1, the oracle twice as good)."""
    rows = [
        {"suite": suite, "family": family, "scoring": scoring, "group": "acceleration", "resolution_um": 10.0,
         "bar rmse": 1.0, "estimator rmse": 1 / value, "oracle rmse": 0.5, "bar / estimator": value,
         "bar / oracle": 2.0}
        for family, value in ratio.items()
    ]  # fmt: skip
    return pd.DataFrame(rows)


def test_g2s_goals_are_6_3_2_2_1_25_in_acceleration_and_3_1_5_then_1_in_velocity_lower_on_sine_at_100_um():
    assert [goal(f, "acceleration", 10.0) for f in FAMILIES] == [6.0, 3.0, 2.0, 1.25, 2.0]
    assert [goal(f, "velocity", 1.0) for f in FAMILIES] == [3.0, 1.5, 1.0, 1.0, 1.0]
    assert [goal("sine", g, 100.0) for g in ("acceleration", "velocity")] == [4.0, 2.0]
    assert goal("point_to_point", "attitude_acceleration", 1.0) == 1.25
    assert goal("multisine", "attitude_rate", 100.0) == 1.5


def test_g2_is_met_only_where_every_family_meets_its_bar():
    met = g2_table(scores(dict(zip(FAMILIES, (6.0, 3.0, 2.5, 1.25, 3.0), strict=True))), "steady")
    assert list(met["G2"]) == ["met"]
    assert met["sine"].iloc[0] == "6.00 (≥ 6; oracle 2.00)"
    missed = g2_table(scores(dict(zip(FAMILIES, (6.0, 3.0, 2.5, 1.24, 3.0), strict=True))), "steady")
    assert list(missed["G2"]) == ["NOT met"]


def test_the_design_suite_must_stay_3x_on_its_slow_sine_like_families_2x_on_multisine_fast_and_never_below_1x():
    ratios = {"sine_slow": 3.1, "sine_between": 6.0, "multisine_fast": 2.0, "chirp_slow": 1.0}
    table, verdict = beyond_table(scores(ratios, "design"))
    goals = dict(zip(table["family"], table["goal"], strict=True))
    assert goals == {"chirp_slow": "≥ 1", "multisine_fast": "≥ 2", "sine_between": "≥ 3", "sine_slow": "≥ 3"}
    assert verdict.endswith(": met.\n")
    assert table.set_index("family").loc["sine_slow", "10 µm"] == "3.10 (oracle 2.00)"  # the linear ceiling beside
    _, missed = beyond_table(scores({"sine_slow": 3.1, "chirp_slow": 0.99}, "design"))
    assert missed.endswith(": NOT met.\n")


def test_the_stretch_goal_names_the_family_furthest_from_its_oracle():
    within = stretch_text(scores(dict(zip(FAMILIES, (5.0, 6.0, 2.5, 1.5, 3.0), strict=True))))
    assert "resolution: met (the furthest: point_to_point, acceleration, 10 µm, at 1.33x the oracle's RMSE)" in within
    beyond = stretch_text(scores(dict(zip(FAMILIES, (5.0, 6.0, 2.5, 1.2, 3.0), strict=True))))
    assert "resolution: NOT met (the furthest: point_to_point, acceleration, 10 µm, at 1.67x" in beyond


def test_g3_is_the_fixed_memory_gates_error_over_the_recurrent_gates_per_family_and_group():
    fixed = scores({"sine": 5.0, "chirp": 2.0})
    recurrent = scores({"sine": 10.0, "chirp": 1.0, "multisine": 3.0})  # a family the fixed gate lacks: left out
    table = g3_table(fixed, recurrent, "steady")
    assert dict(zip(table["family"], table["acceleration"], strict=True)) == {"chirp": 0.5, "sine": 2.0}
    assert g3_table(fixed, recurrent, "from_0.5s").empty


def test_g3_gives_each_recurrent_gate_its_own_verdict_against_the_fixed_memory_gate(monkeypatch):
    ratios = {"gru": {"sine": 4.0, "chirp": 4.0}, "gru_fixed": {"sine": 6.0, "chirp": 2.5}}
    both = lambda found: pd.concat([scores(ratios[r], scoring=s).assign(run_id=r) for r in found["run_id"]  # noqa: E731
                                    for s in ("steady", "from_0.5s")])  # fmt: skip
    monkeypatch.setattr(rate_gate_g3, "study_scores", both)
    fixed = pd.concat([scores({"sine": 5.0, "chirp": 2.0}, scoring=s) for s in ("steady", "from_0.5s")])
    runs = {
        "rate_gate_gru": pd.DataFrame({"run_id": ["gru"]}),
        "rate_gate_gru_fixed": pd.DataFrame({"run_id": ["gru_fixed"]}),
    }
    section = g3_section(fixed, runs)
    assert "G3 for `rate_gate_gru` on the generalization families, steady: NOT met (worst 0.80, best 2.00)." in section
    assert (
        "G3 for `rate_gate_gru_fixed` on the generalization families, steady: met (worst 1.20, best 1.25)." in section
    )
    assert "(run gru_fixed, `sweeps/rate_gate_gru_fixed.yaml`)" in section
    missing = g3_section(fixed, {**runs, "rate_gate_gru_fixed": pd.DataFrame({"run_id": []})})
    assert "No finished runs of `stewart-sweep sweeps/rate_gate_gru_fixed.yaml` in this store." in missing
    assert "G3 for `rate_gate_gru` on the generalization families, from 0.5s: NOT met" in missing


def _seeded(ids: list[str], seeds: list[int], memory: list[str] | None = None) -> pd.DataFrame:
    """Runs `ids` at `seeds`, 10 µm, of recurrent `memory` where given (else logged before the key)."""
    runs = pd.DataFrame({"run_id": ids, "params.seed": [str(s) for s in seeds], "params.sensor.resolution_um": "10.0"})
    return runs if memory is None else runs.assign(**{"params.model.memory": memory})


def test_g3_seed_by_seed_sets_each_recurrent_gate_against_the_fixed_memory_gate_of_its_own_seed(monkeypatch):
    sine = {"f0": 4.0, "f1": 4.0, "f2": 4.0, "r0": 8.0, "r1": 2.0, "r2": 5.0, "q1": 4.0}  # bar / each, steady
    by_run = lambda found: pd.concat([scores({"sine": sine[r], "chirp": 2.0}, scoring=s).assign(run_id=r)  # noqa: E731
                                      for r in found["run_id"] for s in ("steady", "from_0.5s")])  # fmt: skip
    monkeypatch.setattr(rate_gate_g3, "study_scores", by_run)
    fixed = _seeded(["f0", "f1", "f2"], [0, 1, 2])
    recurrent = pd.concat([
        _seeded(["r0"], [0]),  # seed 0's study predates model.memory: a GRU over one gate step's memory
        _seeded(["r1", "r2", "q1"], [1, 2, 1], ["step", "step", "fixed"]),
        _seeded(["lone"], [7], ["step"]),  # no fixed-memory gate of its seed: left out
    ])  # fmt: skip
    table = g3_seeds(fixed, recurrent)
    assert list(zip(table["memory"], table["seed"], table["fixed run"], strict=True)) == [
        ("fixed", 1, "f1"), ("step", 0, "f0"), ("step", 1, "f1"), ("step", 2, "f2")
    ]  # fmt: skip
    assert list(table["steady worst"]) == [1.0, 1.0, 0.5, 1.0]  # fixed RMSE over recurrent: 0.25 / 0.5 on sine
    assert list(table["steady best"]) == [1.0, 2.0, 1.0, 1.25]
    assert list(table["from 0.5s worst"]) == list(table["steady worst"])  # the same ratios scored from 0.5 s
    section = g3_seeds_section(fixed, recurrent)
    assert "memory=fixed: met at 1 of 1 seeds (worst 1.00); memory=step: met at 2 of 3 seeds (worst 0.50)." in section
    assert "No finished runs" in g3_seeds_section(fixed, recurrent[recurrent["run_id"] == "r0"])
    assert "No finished runs" in g3_seeds_section(fixed, pd.DataFrame())


def test_the_seeds_section_sets_the_studys_run_beside_the_seeds_at_their_resolution_and_names_the_widest(monkeypatch):
    ratios = {"s0": 10.0, "s1": 12.0, "s2": 5.0, "other": 99.0}
    warm = {"s0": 2.0, "s1": 6.0, "s2": 3.0, "other": 99.0}  # from 0.5 s

    def by_run(found: pd.DataFrame) -> pd.DataFrame:
        tables = [scores({"sine": ratios[r]}).assign(run_id=r) for r in found["run_id"]]
        tables += [scores({"sine": warm[r]}, scoring="from_0.5s").assign(run_id=r) for r in found["run_id"]]
        return pd.concat(tables, ignore_index=True)

    monkeypatch.setattr(rate_gate_seeds, "study_scores", by_run)
    runs = pd.DataFrame({"run_id": ["s0", "other"], "params.seed": ["0", "0"],
                         "params.sensor.resolution_um": ["10.0", "100.0"]})  # fmt: skip
    seeded = pd.DataFrame({"run_id": ["s1", "s2"], "params.seed": ["1", "2"], "params.sensor.resolution_um": "10.0"})
    section = seeds_section(runs, seeded)
    steady, from_half = section.split("From 0.5 s, the warm-up included, the same runs:")
    assert "| 10.0 | acceleration | sine | 10.00 | 12.00 | 5.00 | 2.40 |" in steady  # the 100 µm run left out
    assert "The widest spread: sine, acceleration, 10 µm, 2.40x between seeds." in steady
    assert "| 10.0 | acceleration | sine | 2.00 | 6.00 | 3.00 | 3.00 |" in from_half
    assert "The widest spread: sine, acceleration, 10 µm, 3.00x between seeds." in from_half
    assert "No finished runs of `stewart-sweep sweeps/rate_gate_seeds.yaml`" in seeds_section(runs, seeded.iloc[:0])


def test_the_seeds_section_of_runs_scored_at_steady_state_alone_has_no_warm_up_table(monkeypatch):
    by_run = lambda found: pd.concat([scores({"sine": 4.0}).assign(run_id=r) for r in found["run_id"]])  # noqa: E731
    monkeypatch.setattr(rate_gate_seeds, "study_scores", by_run)
    runs = pd.DataFrame({"run_id": ["s0"], "params.seed": ["0"], "params.sensor.resolution_um": ["10.0"]})
    seeded = pd.DataFrame({"run_id": ["s1"], "params.seed": ["1"], "params.sensor.resolution_um": ["10.0"]})
    section = seeds_section(runs, seeded)
    assert "| 10.0 | acceleration | sine | 4.00 | 4.00 | 1.00 |" in section
    assert "From 0.5 s" not in section


def test_the_report_says_whether_the_estimator_has_a_correction_and_how_it_trained():
    estimator, _ = shipped_estimator(10.0, 0.02)
    assert estimator.correction_window == 50
    apart = rate_gate.correction_sentence(estimator, 30000)
    assert "over the offsets of the last 50 poses" in apart
    assert apart.endswith("trained on its own for 30,000 Adam steps once the gate was.")
    assert rate_gate.correction_sentence(estimator, 0).endswith("trained with the gate.")
    bare = dataclasses.replace(estimator, gate={k: v for k, v in estimator.gate.items() if not k.startswith("c_")})
    assert rate_gate.correction_sentence(bare, 0) == "It has no nonlinear correction (`model.correction_window=0`)."


def test_g2_seed_by_seed_gives_each_seeds_verdict_and_where_it_misses_its_cell_furthest_below_its_bar():
    table = pd.DataFrame(
        {
            "resolution_um": [10.0, 10.0, 1.0],
            "group": ["velocity", "acceleration", "velocity"],
            "family": ["sine", "point_to_point", "sine"],
            "seed 0": [3.0, 1.3, 3.5],
            "seed 2": [2.4, 1.1, np.nan],  # below 3 and 1.25: sine's velocity is the further below its goal
        }
    )
    text = seed_goals(table)
    assert "- 1 µm: seed 0 met.\n" in text  # seed 2 has no run at 1 µm
    assert "- 10 µm: seed 0 met; seed 2 NOT met (sine velocity 2.40, goal 3).\n" in text


def _best(estimator: float, member: float, family: str = "sine", scoring: str = "steady", group: str = "acceleration",
          name: str | None = None) -> dict:  # fmt: skip
    return {"resolution_um": 10.0, "group": group, "family": family, "scoring": scoring,
            "member": name or f"{family}/501", "bar / estimator": estimator, "bar / member": member}  # fmt: skip


def test_the_members_section_names_the_cell_where_the_best_member_alone_beats_the_gate_furthest():
    best = pd.DataFrame([_best(2.0, 3.0), _best(4.0, 5.0, "chirp"), _best(3.0, 2.0, "multisine")])
    text = rate_gate.members_section(pd.concat([best, pd.DataFrame([_best(1.0, 9.0, scoring="from_0.5s")])]))
    assert (
        "| 10.0 | acceleration | 4.00 (5.00, chirp/501) | 3.00 (2.00, multisine/501) | 2.00 (3.00, sine/501) |" in text
    )
    assert "beats the gate in 2 of 3 cells; furthest on sine, acceleration, 10 µm: 3.00 (sine/501)" in text


def test_the_members_section_says_so_where_the_gate_beats_every_member():
    assert "The gate beats its best member alone on every" in rate_gate.members_section(pd.DataFrame([_best(3.0, 2.0)]))


def test_the_warm_up_section_tells_the_misses_its_bank_cannot_mend_from_those_its_gate_does_not_choose():
    staged = [
        _best(3.3, 3.4, "sine", "from_0.5s", name="best by stage"),  # goal 5: the bank's best misses it too
        _best(2.8, 9.7, "smooth_random", "from_0.5s", name="best by stage"),  # goal 2: met
        _best(0.9, 4.4, "smooth_random", "from_0.5s", "attitude_rate", "best by stage"),  # goal 1: the gate's miss
        _best(1.6, 1.3, "point_to_point", "from_0.5s", name="best by stage"),  # goal 1.5: met, above its bank
    ]
    text = rate_gate.warm_up_section(pd.DataFrame([_best(1.0, 9.0), *staged]))  # its steady row is not this one's
    assert "| 10.0 | acceleration | 1.60 (1.30) | 3.30 (3.40) | 2.80 (9.70) |" in text
    assert "Of the 2 cells where the estimator misses G2 from 0.5 s: in 1 the bank's best by stage misses it" in text
    assert "in 1 the bank holds what G2 asks and the gate does not choose it." in text
    assert "The furthest: smooth_random, attitude_rate, 10 µm, the gate's 0.90 against its bank's 4.40." in text


def test_the_learning_curve_is_its_own_reports_and_rate_gate_md_links_it():
    assert "[`rate_gate_curve.md`](rate_gate_curve.md)" in rate_gate.CURVE_SECTION
    assert "stewart-report rate-gate-curve" in rate_gate.CURVE_SECTION


def test_a_runs_scored_trajectories_are_its_logged_suite_size_or_all():
    assert rate_gate.scored_trajectories(pd.Series({"params.eval.suite_trajectories": "2"})) == 2
    assert rate_gate.scored_trajectories(pd.Series({"params.eval.suite_trajectories": "None"})) is None
    assert rate_gate.scored_trajectories(pd.Series({"params.sensor.resolution_um": "10.0"})) is None


def test_the_sealed_table_keeps_the_worst_seed_of_each_cell_and_holds_it_to_never_worse():
    rows = [
        {"scoring": "steady", "resolution_um": 10.0, "group": "acceleration", "family": "hops", "seed": seed,
         "bar / estimator": ratio, "bar filter": "SG 5/201"}
        for seed, ratio in ((0, 1.4), (1, 0.9), (2, 1.2))
    ] + [
        {"scoring": "from_0.5s", "resolution_um": 10.0, "group": "velocity", "family": "hops", "seed": 0,
         "bar / estimator": 0.85, "bar filter": "Kalman 4, memory 2"},
        {"scoring": "steady", "resolution_um": 10.0, "group": "attitude_rate", "family": "hops", "seed": 0,
         "bar / estimator": 0.1, "bar filter": "SG 3/11"},  # not a group the sealed goal reads
    ]  # fmt: skip
    table = worst_seeds(pd.DataFrame(rows)).set_index(["scoring", "group"])
    assert table.loc[("steady", "acceleration"), "worst"] == 0.9
    assert table.loc[("steady", "acceleration"), "seeds"] == 3
    assert not table.loc[("steady", "acceleration"), "met"]  # one seed below 1x fails the cell
    assert table.loc[("from_0.5s", "velocity"), "met"]  # from 0.5 s the goal is 0.8x
    assert ("steady", "attitude_rate") not in table.index


def test_a_store_without_runs_says_the_sealed_suite_has_nothing_to_score():
    assert "No finished runs to score on it" in sealed_section(pd.DataFrame())
