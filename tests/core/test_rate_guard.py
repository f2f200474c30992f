"""The rate estimator's guard: its reference is exact on motion its fit can hold, it holds an estimate at its caps
only once a value has lain beyond them for GUARD_PERSIST samples in a row, and flags exactly the rows it moved, a
stream carries what a batch sees, and a guard that does not fit is refused."""

from itertools import pairwise

import numpy as np
import pytest

from stewart.core.rate_guard import GUARD_PERSIST, GUARD_SPAN, GUARD_WINDOWS, Guard, GuardRing, guard_caps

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


def test_an_estimate_beyond_its_cap_for_persist_samples_in_a_row_is_held_at_the_cap_and_only_those_rows_flagged(
    rng,
):
    reference = rng.normal(size=(2, 12, 2, 6))
    caps = np.full((2, 6), 0.5)
    estimate = reference + 0.1
    beyond = slice(3, 3 + GUARD_PERSIST + 2)  # a run of GUARD_PERSIST + 2 samples beyond the cap, in one value
    estimate[1, beyond, 1, 4] = reference[1, beyond, 1, 4] + 2.0
    estimate[0, 8, 0, 0] = reference[0, 8, 0, 0] - 0.9  # one sample alone: a run too short to hold
    expected = estimate.copy()
    held_rows = np.arange(3 + GUARD_PERSIST - 1, 3 + GUARD_PERSIST + 2)
    expected[1, held_rows, 1, 4] = reference[1, held_rows, 1, 4] + 0.5
    held = Guard(DT, np.full(6, 1e-6), caps).hold(estimate, reference)
    assert not held[0].any()
    np.testing.assert_array_equal(np.flatnonzero(held[1]), held_rows)
    np.testing.assert_allclose(estimate, expected, rtol=0, atol=1e-12)


def test_a_stream_pushed_in_pieces_holds_what_the_whole_sequence_does(rng):
    poses = 0.05 * np.sin(np.arange(300)[:, None] * DT * rng.uniform(1, 9, 6)) + rng.normal(0, 1e-5, (300, 6))
    guard = Guard(DT, np.full(6, 1e-5), np.full((2, 6), 0.01))
    reference = guard.reference(poses)
    whole = reference + rng.normal(0, 0.008, reference.shape)  # a fifth of the values beyond the caps
    pieces = whole.copy()
    held = guard.hold(whole, reference)
    ring = GuardRing(guard)
    cuts = [0, 1, 2, 40, GUARD_SPAN + 3, 180, 181, 300]
    streamed = np.concatenate([ring.hold(poses[a:b], pieces[a:b]) for a, b in pairwise(cuts)])
    np.testing.assert_array_equal(streamed, held)
    np.testing.assert_allclose(pieces, whole, rtol=0, atol=1e-12)
    assert 0 < held.sum() < len(held)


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
