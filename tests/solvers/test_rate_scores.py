"""Scoring a rate estimator on a suite family: RMSE pooled over a group's channels, at steady state (from 10 s on)
and from 0.5 s, beside the strongest bar tuned on the family's validation part and the per-family oracle."""

from dataclasses import replace

import numpy as np
import pytest
import yaml

from stewart.config.compose import compose
from stewart.config.schemas import RunSpec
from stewart.core.kinematics import PlatformSpec
from stewart.core.paths import PROJECT_ROOT
from stewart.core.rate_gate import RateGate
from stewart.core.rate_gate_parts import savgol_taps
from stewart.core.rate_guard import GUARD_QUANTILE
from stewart.core.sensors import causal_savgol
from stewart.deploy.shipped import shipped_path
from stewart.solvers import rate_scores
from stewart.solvers.bar import PARTS
from stewart.solvers.rate_scores import (
    BEST_BY_STAGE,
    GROUPS,
    bank_scores,
    encoder_suite,
    family_scores,
    nr_part,
    steady_start,
    suite_spec,
    warm_up_stages,
)

DT = 0.02
TAUS = {"accel": (1.0, 5.0, 20.0), "residual": (2.0, 8.0)}  # s


def savgol_estimator(window=51, order=3) -> RateGate:
    """A rate estimator whose one member is a growing Savitzky-Golay fit: it is that fit from 6 poses on."""
    taps = savgol_taps(window, order, DT)
    gate = {"mean": np.zeros((6, 5)), "std": np.ones((6, 5)), "w1": np.zeros((2, 11)), "b1": np.zeros(2),
            "w2": np.zeros((2, 2)), "b2": np.zeros(2), "w3": np.zeros((2, 2)), "b3": np.zeros(2)}  # fmt: skip
    return RateGate(DT, np.array([window]), taps, TAUS, ("savgol/51",), gate, 5,
                    growing=((0, order, 6),))  # fmt: skip


def test_an_estimators_scores_are_its_rmse_pooled_over_each_groups_channels_from_10_s_and_from_0_5_s_on():
    spec = RunSpec.from_config(compose(["sensor=encoder"]))
    suite = suite_spec("design", 3)
    estimator = savgol_estimator()
    rows = {(r["scoring"], r["group"]): r for r in family_scores(spec, estimator, suite, "sine_slow", "encoder_10um")}
    poses, exact = nr_part(spec.platform, suite, "sine_slow", "encoder_10um", "scored")
    rate, accel = causal_savgol(poses, DT, 51, 3)
    estimate = np.concatenate([rate, accel], axis=-1)
    assert steady_start(DT) == 500  # 10 s, whatever the bank: the member's 51 samples are long full
    for scoring, first in (("steady", 500), ("from_0.5s", 25)):
        for group, channels in GROUPS.items():
            direct = np.sqrt(np.mean((estimate - exact)[:, first:, channels] ** 2))
            row = rows[scoring, group]
            assert row["estimator rmse"] == pytest.approx(direct, rel=1e-9)
            parts = {part: row[f"{part} rmse"] for part in PARTS}
            assert row["bar rmse"] in parts.values()  # one part's, the one validation chose, not the least here
            assert row["bar filter"] in {row[f"{part} filter"] for part in PARTS}
    assert np.isnan(rows["from_0.5s", "acceleration"]["oracle rmse"])
    assert rows["steady", "acceleration"]["oracle rmse"] > 0


def two_savgol_members() -> RateGate:
    """A bank of two Savitzky-Golay members, cubic over 51 poses and quadratic over 25, under a gate of zeros."""
    shapes = {"mean": (6, 10), "std": (6, 10), "w1": (2, 16), "b1": (2,), "w2": (2, 2), "b2": (2,), "w3": (4, 2),
              "b3": (4,)}  # fmt: skip
    gate = {name: np.ones(shape) if name == "std" else np.zeros(shape) for name, shape in shapes.items()}
    taps = np.concatenate([savgol_taps(51, 3, DT), savgol_taps(25, 2, DT)], axis=-1)
    return RateGate(DT, np.array([51, 25]), taps, TAUS, ("sg3/51", "sg2/25"), gate, 5)


def test_the_warm_up_stages_are_cut_where_each_members_window_fills():
    assert warm_up_stages(two_savgol_members(), 10, 1000) == [(10, 24), (24, 50), (50, 1000)]
    assert warm_up_stages(two_savgol_members(), 30, 1000) == [(30, 50), (50, 1000)]  # the 25's filled before


def test_each_member_alone_is_scored_as_the_estimator_is_at_steady_state_and_the_best_by_stage_from_the_warm_up():
    spec = RunSpec.from_config(compose(["sensor=encoder"]))
    suite = suite_spec("design", 3)
    # at 100 µm, on slow motion, a member not yet ready (estimating 0) would beat the 25's noisy estimates: the
    # bound must not count it
    table = bank_scores(spec.platform, two_savgol_members(), suite, "sine_slow", "encoder_100um", 25)
    poses, exact = nr_part(spec.platform, suite, "sine_slow", "encoder_100um", "scored")
    squares = {}
    for member, window, order in (("sg3/51", 51, 3), ("sg2/25", 25, 2)):
        estimate = np.concatenate(causal_savgol(poses, DT, window, order), axis=-1)
        squares[member] = (estimate - exact) ** 2
        steady = table[(table["scoring"] == "steady") & (table["member"] == member)].set_index("group")
        for group, channels in GROUPS.items():
            direct = np.sqrt(np.mean(squares[member][:, 500:, channels]))  # from 10 s
            assert steady.loc[group, "member rmse"] == pytest.approx(direct, rel=1e-6)
    staged = table[table["scoring"] == "from_0.5s"].set_index("group")
    assert set(staged["member"]) == {BEST_BY_STAGE}
    for group, channels in GROUPS.items():
        # until the 51's window fills only the 25 is ready; from then on, whichever of the two errs less
        early = squares["sg2/25"][:, 25:50, channels].sum()
        late = min(squares[m][:, 50:, channels].sum() for m in squares)
        direct = np.sqrt((early + late) / squares["sg2/25"][:, 25:, channels].size)
        assert staged.loc[group, "member rmse"] == pytest.approx(direct, rel=1e-6)


def test_a_step_the_suite_has_no_encoder_for_is_read_by_its_encoder_at_that_step_with_noise_of_its_own():
    suite = suite_spec("design", 2)
    assert encoder_suite(suite, 10.0) == (suite, "encoder_10um")
    wider, key = encoder_suite(suite, 3.0)
    assert key == "encoder_3um"
    assert wider.sensors[key].resolution_um == 3.0
    assert set(wider.sensors) == {*suite.sensors, key}
    inputs, _ = rate_scores.family_set(RunSpec.from_config(compose([])).platform, wider, "sine_slow", "scored")
    three = rate_scores.measured(wider, "sine_slow", key, inputs)[..., :6]
    counts = three / 3e-6
    np.testing.assert_allclose(counts, np.round(counts), atol=1e-6)  # whole counts of 3 µm
    exact = suite_spec("generalization", 2)
    with pytest.raises(ValueError, match="suite generalization has no encoder to read a 3 µm step with"):
        encoder_suite(replace(exact, sensors={"ideal": exact.sensors["ideal"]}), 3.0)


def test_a_run_with_suite_trajectories_scores_tunes_and_fits_on_that_many_of_each_family(monkeypatch):
    spec = RunSpec.from_config(compose(["sensor=encoder", "eval.suite_trajectories=2"]))
    drawn, real = [], rate_scores.family_set

    def counted(*args):
        found = real(*args)
        drawn.append(len(found[0]))
        return found

    monkeypatch.setattr(rate_scores, "family_set", counted)
    table = rate_scores.score_suite(spec, savgol_estimator(), suites=("design",))[1]
    families = suite_spec("design").families
    assert drawn == [2] * 3 * len(families)  # validation, oracle and scored parts of each
    assert set(table["family"]) == set(families)
    small = suite_spec("design", 2)
    assert (small.validation_trajectories, small.oracle_trajectories) == (2, 2)
    assert {f.trajectories for f in small.families.values()} == {2}
    assert {f.trajectories for f in suite_spec("design").families.values()} != {2}


def test_every_sweep_over_the_rate_estimator_optimises_a_score_that_score_suite_logs():
    sweeps = sorted((PROJECT_ROOT / "sweeps").glob("rate_gate*.yaml"))
    assert sweeps
    for path in sweeps:
        metric = yaml.safe_load(path.read_text())["metric"]
        prefix, suite, family, scoring, group, name = metric.split("/")
        assert (prefix, scoring) in {("suite", "steady"), ("suite", "from_0.5s")}, path.name
        assert family in suite_spec(suite).families, path.name
        assert group in GROUPS, path.name
        assert name in {f"{part}_over_estimator" for part in ("bar", *PARTS)} | {"bar_over_oracle"}, path.name


@pytest.mark.slow
def test_a_guard_calibrated_on_the_families_holds_almost_none_of_them_and_pulls_a_quick_move_toward_the_truth():
    estimator = RateGate.read(shipped_path(10.0))
    platform = PlatformSpec.from_config(estimator.meta["platform"])
    guarded = rate_scores.calibrated(platform, replace(estimator, guard=None), 10.0, 25, trajectories=2)
    assert guarded.guard.quantile == GUARD_QUANTILE
    suite, sensor = encoder_suite(suite_spec("generalization", 2), 10.0)
    held = [guarded.flagged(nr_part(platform, suite, f, sensor, "validation")[0])[2][:, 25:] for f in suite.families]
    assert np.concatenate(held, axis=1).mean() <= 12 * (1 - GUARD_QUANTILE)  # a row is held if any channel is
    design, sensor = encoder_suite(suite_spec("design", 1), 10.0)
    poses, exact = nr_part(platform, design, "point_to_point_quick", sensor, "scored")
    bare, ours = (np.concatenate(e.apply(poses), axis=-1) for e in (replace(guarded, guard=None), guarded))
    for group in (slice(0, 3), slice(6, 9)):  # velocity, acceleration
        assert rmse(ours[:, 25:, group], exact[:, 25:, group]) < rmse(bare[:, 25:, group], exact[:, 25:, group])


def rmse(estimate: np.ndarray, exact: np.ndarray) -> float:
    return float(np.sqrt(np.mean((estimate - exact) ** 2)))
