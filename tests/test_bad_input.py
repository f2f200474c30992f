"""Bad input gets a clear ValueError naming the problem, from every kinematics function."""

import numpy as np
import pytest

from stewart.kinematics import (
    forward_kinematics,
    inverse_kinematics,
    jacobian,
    leg_rates,
    pose_rates,
    rotation_matrix,
)

SIX = np.array([0.0, 0.0, 2.0, 0.0, 0.0, 0.0])
LEGS = np.full(6, 2.157)
CALLS = {
    "rotation_matrix": (lambda p, a: rotation_matrix(*a), [np.zeros(3)]),
    "inverse_kinematics": (lambda p, a: inverse_kinematics(p, *a), [SIX]),
    "jacobian": (lambda p, a: jacobian(p, *a), [SIX]),
    "leg_rates": (lambda p, a: leg_rates(p, *a), [SIX, np.zeros(6), np.zeros(6)]),
    "forward_kinematics": (lambda p, a: forward_kinematics(p, *a), [LEGS, SIX]),
    "pose_rates": (lambda p, a: pose_rates(p, *a), [SIX, np.zeros(6), np.zeros(6)]),
    "check_stroke": (lambda p, a: p.check_stroke(*a), [LEGS]),
}
CASES = [(name, arg) for name, (_, args) in CALLS.items() for arg in range(len(args))]


@pytest.mark.parametrize(("name", "arg"), CASES)
@pytest.mark.parametrize("bad", [np.nan, np.inf, -np.inf])
def test_nan_or_inf_anywhere_is_rejected(platform, name, arg, bad):
    call, args = CALLS[name]
    args = [a.copy() for a in args]
    args[arg][1] = bad
    with pytest.raises(ValueError, match="NaN or inf"):
        call(platform, args)


@pytest.mark.parametrize(("name", "arg"), CASES)
def test_wrong_trailing_shape_names_the_expected_shape(platform, name, arg):
    call, args = CALLS[name]
    args = list(args)
    args[arg] = np.zeros((4, 5))
    with pytest.raises(ValueError, match=r"shape \(\.\.\., [36]\), got \(4, 5\)"):
        call(platform, args)


def test_leading_shapes_that_do_not_broadcast_are_rejected(platform):
    with pytest.raises(ValueError, match="do not broadcast"):
        leg_rates(platform, np.zeros((3, 6)) + SIX, np.zeros((4, 6)), np.zeros(6))


@pytest.mark.parametrize("tol", [0.0, -1e-6, float("nan"), float("inf"), "1e-6"])
def test_bad_tolerance_is_rejected(platform, tol):
    with pytest.raises(ValueError, match="tol"):
        forward_kinematics(platform, LEGS, SIX, tol=tol)


@pytest.mark.parametrize("max_iter", [-1, 2.5, True])
def test_bad_iteration_cap_is_rejected(platform, max_iter):
    with pytest.raises(ValueError, match="max_iter"):
        forward_kinematics(platform, LEGS, SIX, max_iter=max_iter)
