"""The sealed suite's motion kinds: their rates and accelerations are their poses' derivatives, each is the
motion it says it is (a hop holds one frequency between its ramps, a cruise has constant-speed stretches), every
leg stays in the stroke, and no config but the sealed suite names them."""

import math
from pathlib import Path

import numpy as np
import pytest

from stewart.core.kinematics import inverse_kinematics
from stewart.core.paths import CONF_DIR, PROJECT_ROOT
from stewart.core.sampling import time_grid
from stewart.core.trajectories import draw, motion
from stewart.solvers.rate_scores import suite_spec

SUITE = suite_spec("sealed")
KINDS = ("hops", "plateau", "drift", "cruise")
STEPS, DT = 1000, 0.02


@pytest.fixture(scope="module", params=KINDS)
def kind(request, platform):
    process = SUITE.families[request.param].process
    return request.param, process, draw(platform, process, STEPS, DT, seed=11, indices=np.arange(6)).parameters


def test_the_sealed_suite_has_its_four_kinds_and_each_is_a_family_of_its_own():
    assert tuple(SUITE.families) == KINDS
    assert [family.process.name for family in SUITE.families.values()] == list(KINDS)


def test_each_kinds_rate_and_acceleration_are_its_poses_derivatives_by_central_differences(kind, platform):
    _, process, params = kind
    h = 1e-4  # s
    t = np.linspace(0.5, 19.0, 400)
    pose, rate, accel = motion(platform, process, params, t)
    ahead, behind = (motion(platform, process, params, t + step) for step in (h, -h))
    np.testing.assert_allclose(rate, (ahead[0] - behind[0]) / (2 * h), rtol=1e-5, atol=1e-7)
    np.testing.assert_allclose(accel, (ahead[1] - behind[1]) / (2 * h), rtol=1e-4, atol=1e-5)
    np.testing.assert_allclose(accel, (ahead[0] - 2 * pose + behind[0]) / h**2, rtol=1e-3, atol=1e-3)


def test_every_leg_of_every_kind_stays_in_the_stroke(kind, platform):
    _, process, params = kind
    pose = motion(platform, process, params, time_grid(STEPS, DT))[0]
    assert not platform.check_stroke(inverse_kinematics(platform, pose)).any()


def test_between_its_ramps_a_hop_holds_one_of_its_drawn_frequencies(platform):
    process = SUITE.families["hops"].process
    params = draw(platform, process, STEPS, DT, seed=3, indices=np.arange(4)).parameters
    first_hop = params["hop"][:, 0]
    t = np.linspace(0.0, first_hop.min() - 0.1, 300)  # before the first hop: the first frequency, held
    pose, _, accel = motion(platform, process, params, t)
    offset = pose - platform.home_pose
    keep = np.abs(offset) > 0.3 * np.abs(offset).max(axis=1, keepdims=True)
    omega_squared = -accel[keep] / offset[keep]  # a pure sine: x'' = -ω² x
    expected = np.broadcast_to((2 * math.pi * params["frequency"][:, 0])[:, None] ** 2, offset.shape)[keep]
    np.testing.assert_allclose(omega_squared, expected, rtol=1e-9)
    assert ((params["frequency"] >= 0.02) & (params["frequency"] <= 0.3)).all()


def test_a_cruise_moves_at_constant_speed_between_its_accelerations(platform):
    process = SUITE.families["cruise"].process
    params = draw(platform, process, STEPS, DT, seed=5, indices=np.arange(4)).parameters
    _, rate, accel = motion(platform, process, params, time_grid(STEPS, DT))
    cruising = (np.abs(accel).max(axis=-1) == 0.0) & (np.abs(rate).max(axis=-1) > 1e-4)
    assert cruising.mean() > 0.1  # minimum jerk's moves never have zero acceleration at speed


def test_a_plateau_stays_within_its_amplitude_and_dwells_near_it(platform):
    process = SUITE.families["plateau"].process
    params = draw(platform, process, STEPS, DT, seed=9, indices=np.arange(4)).parameters
    pose = motion(platform, process, params, time_grid(STEPS, DT))[0]
    amplitude = params["amplitude"][:, None]
    offset = np.abs(pose - platform.home_pose)
    assert (offset <= amplitude * (1 + 1e-12)).all()
    assert (offset > 0.8 * amplitude).mean() > 0.5  # a sine spends 41 % of its time there


def _naming(root: Path, words: tuple[str, ...]) -> set[str]:
    """The files under `root` (configs and sweeps: YAML) that name any of `words`."""
    return {
        str(path.relative_to(PROJECT_ROOT))
        for path in root.rglob("*.yaml")
        if any(word in path.read_text() for word in words)
    }


def test_no_config_or_sweep_but_the_sealed_suite_names_it_or_its_kinds():
    words = ("sealed", *(f"{kind}_schema" for kind in KINDS), *(f"name: {kind}" for kind in KINDS))
    assert _naming(CONF_DIR, words) | _naming(PROJECT_ROOT / "sweeps", words) == {"conf/suite/sealed.yaml"}
    assert not any((CONF_DIR / "trajectory" / f"{kind}.yaml").exists() for kind in KINDS)


def test_a_hops_pose_rate_and_acceleration_run_on_unbroken_through_each_ramp(platform):
    process = SUITE.families["hops"].process
    params = draw(platform, process, STEPS, DT, seed=3, indices=np.arange(1)).parameters
    ends = np.concatenate([params["hop"][0], params["hop"][0] + process.ramp_s])  # where each ramp starts and ends
    eps = 1e-7  # s
    for edge in ends[ends < 19.0]:
        before, after = (motion(platform, process, params, np.array([edge + step])) for step in (-eps, eps))
        for quantity, (a, b) in enumerate(zip(before, after, strict=True)):
            np.testing.assert_allclose(a, b, rtol=0, atol=1e-5, err_msg=f"quantity {quantity} at {edge:.3f} s")
