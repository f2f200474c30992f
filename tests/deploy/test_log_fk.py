"""FK over a user's own log: poses where the truth is known, the trust columns, and bad logs named."""

import numpy as np

from stewart.config.compose import compose
from stewart.config.schemas import FKSpec
from stewart.core import channels
from stewart.core.kinematics import NR_TOL
from stewart.deploy import log_fk as logs
from stewart.solvers.learned import LearnedFK
from stewart.training.train import build
from tests.conftest import POSE_ATOL, SMOKE_RUN, as_log


def spec(**changes) -> FKSpec:
    values = {"input": "in.csv", "out": "out.csv", "solver": "newton"} | changes
    return FKSpec.from_config(compose([f"{k}={v}" for k, v in values.items()], config_name="fk"))


def test_newton_over_an_exact_log_gives_the_true_pose_and_rates_and_says_it_converged(motion):
    legs, truth, dt = motion
    out = logs.solve_log(spec(), as_log(legs, dt), SMOKE_RUN.platform, None)
    np.testing.assert_allclose(out[list(channels.TARGET_NAMES)].to_numpy(), truth, atol=POSE_ATOL)
    assert out["converged"].all()
    assert (out["residual"] <= NR_TOL).all()
    assert not out[["fallback", "out_of_stroke", "skipped"]].to_numpy().any()


def test_a_log_without_rates_gets_them_from_the_causal_estimator(motion):
    legs, truth, dt = motion
    out = logs.solve_log(spec(), as_log(legs, dt, rates=False), SMOKE_RUN.platform, None)
    np.testing.assert_allclose(out[list(channels.TARGET_NAMES[:6])].to_numpy(), truth[:, :6], atol=POSE_ATOL)
    velocity = out[list(channels.TARGET_NAMES[6:9])].to_numpy()[20:]  # after the estimator's start-up
    assert np.abs(velocity - truth[20:, 6:9]).max() < 0.02 * np.abs(truth[:, 6:9]).max()


def test_the_hybrid_flags_each_row_where_it_fell_back_to_the_network(motion):
    legs, _, dt = motion
    _, model = build(SMOKE_RUN)  # untrained: a poor first guess
    out = logs.solve_log(spec(solver="hybrid"), as_log(legs, dt), SMOKE_RUN.platform, LearnedFK(model))
    converged = out["converged"].to_numpy(dtype=bool)
    assert (out["fallback"].to_numpy() == ~converged).all()
    assert (out["residual"][converged] < 1e-8).all()
    learned = logs.solve_log(spec(solver="learned"), as_log(legs, dt), SMOKE_RUN.platform, LearnedFK(model))
    assert learned["converged"].isna().all()  # no NR ran
    assert (learned["residual"] > 0).all()


def test_lengths_outside_the_stroke_are_flagged_not_clipped(motion):
    legs, _, dt = motion
    log = as_log(legs, dt)
    high = SMOKE_RUN.platform.leg_limits[1]
    log.loc[7, "L3"] = high + 0.01
    out = logs.solve_log(spec(), log, SMOKE_RUN.platform, None)
    assert list(np.flatnonzero(out["out_of_stroke"])) == [7]
    assert out.loc[7, "residual"] <= NR_TOL  # solved for the length as measured
