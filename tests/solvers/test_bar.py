"""The strongest classical bar: its grid is the issue's whatever the bank, each part's choice is what an
exhaustive search over its grid picks, per rate group and scoring, and the bar is the part validation prefers."""

import numpy as np
import pytest

from stewart.config.compose import compose
from stewart.config.schemas import RunSpec
from stewart.core import channels
from stewart.solvers import bar as bar_module
from stewart.solvers.bar import (
    AFTER_WARMUP,
    AW_WINDOWS,
    GROUPS,
    KALMAN_ORDERS,
    PARTS,
    SG_ORDERS,
    SG_WINDOWS,
    BarFilter,
    Candidate,
    part_rates,
    tune_bar,
)
from stewart.solvers.rate_scores import nr_truth, suite_spec

DT = 0.02
STARTS = {"steady": 150, "from_0.5s": 25}


def test_the_grid_spans_sg_orders_2_to_6_over_5_to_501_samples_kalman_orders_3_to_5_and_windows_to_501():
    assert SG_ORDERS == (2, 3, 4, 5, 6)
    algebraic = [c for c in bar_module.grid() if c.part == "algebraic"]
    assert {c.order for c in algebraic} == {*SG_ORDERS, 7}
    assert {c.setting for c in algebraic} == set(SG_WINDOWS)
    assert min(c.taper for c in algebraic) > 0  # an untapered one would be SG's own
    assert (SG_WINDOWS[0], SG_WINDOWS[-1]) == (5, 501)
    assert KALMAN_ORDERS == (3, 4, 5)
    assert (AW_WINDOWS[0], AW_WINDOWS[-1]) == (5, 501)
    parts = {c.part for c in bar_module.grid()}
    assert parts == set(PARTS)


@pytest.fixture(scope="module")
def validation():
    """NR's poses (3, 300, 6) of the generalization suite's point_to_point validation trajectories at 10 µm, their
    true poses and exact rates and accelerations (3, 300, 12)."""
    spec = RunSpec.from_config(compose(["sensor=encoder"]))
    suite = suite_spec("generalization", 3)
    poses, truth = nr_truth(spec.platform, suite, "point_to_point", "encoder_10um", "validation")
    return poses[:, :300], truth[:, :300, channels.POSE], truth[:, :300, channels.RATE.start :]


SMALL = [Candidate("savgol", 2, 11), Candidate("savgol", 3, 21), Candidate("savgol", 5, 41),
         Candidate("kalman", 3, 2.0), Candidate("kalman", 4, 8.0), Candidate("adaptive", 2, 2.0),
         Candidate("adaptive", 3, 4.0), Candidate("algebraic", 3, 21, 2.0),
         Candidate("algebraic", 5, 41, 6.0)]  # fmt: skip


def test_each_parts_choice_is_what_an_exhaustive_search_over_its_grid_picks(monkeypatch, validation):
    poses, true_poses, exact = validation
    monkeypatch.setattr(bar_module, "grid", lambda: iter(SMALL))
    tuned = tune_bar(DT, poses, true_poses, exact, STARTS)
    noise = np.sqrt(np.mean((poses - true_poses) ** 2, axis=(0, 1)))
    for scoring, first in STARTS.items():
        for group, rows in GROUPS.items():
            for part in PARTS:
                errors = {}
                for candidate in (c for c in SMALL if c.part == part):
                    estimate = np.concatenate(part_rates(candidate, poses, DT, noise), axis=-1)
                    errors[candidate] = np.sqrt(np.mean((estimate - exact)[:, first:, rows] ** 2))
                choice = tuned.choices[scoring, group][part]
                assert choice.candidate == min(errors, key=errors.get)
                assert choice.validation_rmse == pytest.approx(min(errors.values()), rel=1e-9)
            parts = tuned.choices[scoring, group]
            assert tuned.best(scoring, group) == min(parts, key=lambda p: parts[p].validation_rmse)


def test_the_bars_score_is_the_part_validation_chose_not_the_least_on_the_scored_poses(monkeypatch, validation):
    poses, true_poses, exact = validation
    monkeypatch.setattr(bar_module, "grid", lambda: iter(SMALL))
    tuned = tune_bar(DT, poses, true_poses, exact, STARTS)
    scored = tuned.scores(poses[::-1], exact[::-1], STARTS)  # the same trajectories in another order
    for cell in tuned.choices:
        assert scored["bar"][cell] == scored[tuned.best(*cell)][cell]
        for part in PARTS:
            # on the very validation trajectories, each part scores what its choice scored in tuning
            assert scored[part][cell] == pytest.approx(tuned.choices[cell][part].validation_rmse, rel=1e-9)


def test_the_bar_as_a_filter_gives_each_groups_channels_from_the_part_validation_chose_for_it(monkeypatch, validation):
    poses, true_poses, exact = validation
    monkeypatch.setattr(bar_module, "grid", lambda: iter(SMALL))
    tuned = tune_bar(DT, poses, true_poses, exact, {AFTER_WARMUP: 25})
    rate, accel = BarFilter(None, tuned, AFTER_WARMUP).apply(poses)
    found = np.concatenate([rate, accel], axis=-1)
    chose = {g: tuned.choices[AFTER_WARMUP, g][tuned.best(AFTER_WARMUP, g)].candidate for g in GROUPS}
    assert len(set(chose.values())) > 1  # not one filter for every group: the test would not tell them apart
    for group, rows in GROUPS.items():
        np.testing.assert_array_equal(found[..., rows], tuned.rates(chose[group], poses)[..., rows])
