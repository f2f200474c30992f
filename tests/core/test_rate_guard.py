"""The rate estimator's guard: its reference is exact on motion its fit can hold, its caps are the gaps' quantile,
and a guard that does not fit is refused. What it holds, in a stream and in a batch, is the estimator's to test
(tests/core/test_rate_gate.py), since it runs inside the estimator's step."""

import numpy as np
import pytest

from stewart.core.rate_guard import GUARD_WINDOWS, Guard, guard_caps

DT = 0.02


def cubic(steps: int = 200) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Poses (1, T, 6) of a cubic in time per DOF, with their exact rate and acceleration (1, T, 6) each."""
    t = np.arange(steps)[:, None] * DT
    a, b, c = np.linspace(0.01, 0.06, 6), np.linspace(-0.2, 0.1, 6), np.linspace(0.3, -0.4, 6)
    poses = 0.1 + a * t + b * t**2 + c * t**3
    return poses[None], (a + 2 * b * t + 3 * c * t**2)[None], (2 * b + 6 * c * t)[None]


def test_the_reference_is_the_exact_rate_and_acceleration_of_a_cubic_once_its_shortest_window_is_full():
    poses, rate, accel = cubic()
    reference = Guard(DT, np.full(6, 1e-6), np.zeros((2, 6))).reference(poses)
    full = GUARD_WINDOWS[0] - 1
    np.testing.assert_allclose(reference[0, full:, 0], rate[0, full:], rtol=0, atol=1e-9)
    np.testing.assert_allclose(reference[0, full:, 1], accel[0, full:], rtol=0, atol=1e-7)


def test_the_caps_are_each_quantitys_and_dofs_quantile_of_the_gaps_magnitude(rng):
    gaps = rng.normal(size=(3, 500, 2, 6)) * np.arange(1, 13).reshape(2, 6)
    caps = guard_caps(gaps, 0.9)
    for q in range(2):
        for d in range(6):
            assert caps[q, d] == pytest.approx(np.quantile(np.abs(gaps[..., q, d]), 0.9))


@pytest.mark.parametrize(
    ("noise", "caps", "named"),
    [
        (np.full(5, 1e-6), np.ones((2, 6)), "noise must be (6,)"),
        (np.zeros(6), np.ones((2, 6)), "noise must be (6,) and positive"),
        (np.full(6, 1e-6), np.ones((6,)), "caps must be (2, 6)"),
        (np.full(6, 1e-6), -np.ones((2, 6)), "caps must be (2, 6) and non-negative"),
    ],
)
def test_a_guard_that_does_not_fit_is_refused_naming_what(noise, caps, named):
    with pytest.raises(ValueError, match=named.replace("(", r"\(").replace(")", r"\)")):
        Guard(DT, noise, caps)
    with pytest.raises(ValueError, match="persist must be at least 1 sample, got 0"):
        Guard(DT, np.full(6, 1e-6), np.ones((2, 6)), persist=0)


def test_a_guard_read_from_a_file_of_before_it_waited_holds_at_once():
    guard = Guard(DT, np.full(6, 1e-6), np.ones((2, 6)))
    meta = guard.to_meta()
    assert Guard.from_meta(DT, meta).persist == guard.persist
    del meta["persist"]
    assert Guard.from_meta(DT, meta).persist == 1
