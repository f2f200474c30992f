"""A user's log of leg lengths: read, and checked before any solver runs, each fault named."""

import numpy as np
import pytest

from stewart.deploy import leg_log
from tests.conftest import as_log


@pytest.mark.parametrize(
    ("damage", "message"),
    [
        (lambda log: log.drop(columns=["L4"]), r"lacks columns \['L4'\]"),
        (lambda log: log.drop(columns=["ddL2"]), r"lacks \['ddL2'\]"),
        (lambda log: log.iloc[[0, 1, 3, 2, 4, 5]], r"t is not increasing: row 3"),
        (lambda log: log.drop(index=[4]), r"t is not evenly spaced: row 4"),
        (
            lambda log: log.assign(L2=log["L2"].where(log.index != 5)),
            r"1 row\(s\) have missing values, the first row 5",
        ),
    ],
    ids=["missing-length", "partial-rates", "unsorted", "irregular", "nan-stop"],
)
def test_a_bad_log_is_refused_naming_the_first_offending_row(motion, damage, message):
    legs, _, dt = motion
    log = damage(as_log(legs[:12], dt)).reset_index(drop=True)
    with pytest.raises(ValueError, match=message):
        leg_log.check_log(log, nan="stop")


def test_an_unreadable_or_foreign_log_is_named(tmp_path):
    (tmp_path / "legs.parquet").write_bytes(b"not parquet")
    with pytest.raises(Exception, match="is not a readable parquet file"):
        leg_log.read_log(tmp_path / "legs.parquet")
    (tmp_path / "legs.txt").write_text("t,L1\n")
    with pytest.raises(ValueError, match=r"must be \.csv or \.parquet"):
        leg_log.read_log(tmp_path / "legs.txt")
    with pytest.raises(FileNotFoundError, match="no log file"):
        leg_log.read_log(tmp_path / "none.csv")


def _lengths(rng, steps=1000, amplitude=0.02):
    """Six smooth leg lengths (m), each a slow sine about 0.5 m."""
    t = np.arange(steps) * 0.02
    return 0.5 + amplitude * np.sin(2 * np.pi * rng.uniform(0.05, 0.3, 6) * t[:, None] + rng.uniform(0, 6, 6))


@pytest.mark.parametrize("step_um", [0.5, 1.0, 3.0, 10.0, 30.0, 100.0, 200.0])
def test_an_encoders_step_is_read_from_the_whole_counts_its_lengths_move_by(rng, step_um):
    counts = np.round(_lengths(rng) / (step_um * 1e-6))
    lengths = counts * step_um * 1e-6 + 0.123456  # an offset moves no increment
    reading = leg_log.read_encoder(lengths, np.ones(len(lengths), dtype=bool))
    assert reading.step_um == pytest.approx(step_um, rel=1e-6)
    assert reading.describe() == f"the log's encoder step is {step_um:.4g} µm"


def test_a_log_that_always_moves_two_counts_at_once_reads_their_common_step_not_its_smallest_move(rng):
    base = np.round(_lengths(rng) / 20e-6) * 20e-6  # every increment a multiple of 20 µm …
    lengths = base + 10e-6 * (np.arange(len(base)) % 2 == 1)[:, None] * (np.arange(6) == 0)  # … but one leg's by 10
    assert leg_log.read_encoder(lengths, np.ones(len(lengths), dtype=bool)).step_um == pytest.approx(10.0, rel=1e-6)


def test_a_log_with_no_step_gets_its_noise_read_and_the_step_that_noise_would_be(rng):
    lengths = _lengths(rng) + rng.normal(0, 3e-6, (1000, 6))  # an analog sensor: 3 µm rms
    reading = leg_log.read_encoder(lengths, np.ones(len(lengths), dtype=bool))
    assert reading.step_um is None
    assert reading.noise_um == pytest.approx(3.0, rel=0.15)
    assert reading.equivalent_step_um == pytest.approx(reading.noise_um * np.sqrt(12))
    assert "shows no encoder step; its noise, " in reading.describe()


def test_a_skipped_row_breaks_the_increments_and_too_few_moves_read_no_step(rng):
    lengths = np.round(_lengths(rng) / 10e-6) * 10e-6
    kept = np.ones(len(lengths), dtype=bool)
    kept[500] = False
    lengths[500] = 0.777777  # a bad row: were it read, no step would fit
    assert leg_log.read_encoder(lengths, kept).step_um == pytest.approx(10.0, rel=1e-6)
    still = np.full((30, 6), 0.5)
    still[10:, 0] += 10e-6  # one move in 30 rows
    assert leg_log.read_encoder(still, np.ones(30, dtype=bool)).step_um is None


def test_a_log_that_moves_many_counts_every_row_reads_its_step_from_how_its_moves_change(rng):
    k = np.arange(1000)[:, None]
    fast = 0.3 + 200e-6 * k + 5e-4 * np.sin(2 * np.pi * k / 300 + rng.uniform(0, 6, 6))  # 19 to 21 counts a row
    lengths = np.round(fast / 10e-6) * 10e-6
    moves = np.abs(np.diff(lengths, axis=0))
    assert moves.min() > 15 * 10e-6
    assert leg_log.read_encoder(lengths, np.ones(len(lengths), dtype=bool)).step_um == pytest.approx(10.0, rel=1e-6)


def test_a_log_re_zeroed_mid_way_names_the_row_it_left_its_step_at_and_takes_the_noise_path(rng):
    lengths = np.round(_lengths(rng) / 10e-6) * 10e-6
    lengths[600:, 2] += 3.7e-6  # axis 3 re-zeroed: from row 600 on its counts sit on another grid
    reading = leg_log.read_encoder(lengths, np.ones(len(lengths), dtype=bool))
    assert (reading.step_um, reading.lead_step_um, reading.off_rows) == (None, pytest.approx(10.0), (600,))
    assert reading.warning() == (
        "the log's lengths move in whole steps of 10 µm, but not at rows 600 (a step that changes, as two encoders"
        " or a re-zeroed axis give, or moves by a fraction of a count): its noise level is used instead"
    )


def test_lengths_that_go_back_by_a_fraction_of_a_count_are_named_row_by_row_the_rest_counted(rng):
    lengths = np.round(_lengths(rng) / 10e-6) * 10e-6
    lengths[300:308, 0] -= 3.7e-6  # eight rows a fraction of a count back, then on the grid again
    reading = leg_log.read_encoder(lengths, np.ones(len(lengths), dtype=bool))
    assert reading.step_um is None
    assert reading.off_rows == (300, 308)
    clean = np.round(_lengths(rng) / 10e-6) * 10e-6
    assert leg_log.read_encoder(clean, np.ones(len(clean), dtype=bool)).warning() is None
    jittery = clean.copy()
    jittery[300:320:2, 1] += 3.7e-6  # ten rows off the grid and back: twenty increments off it
    named = leg_log.read_encoder(jittery, np.ones(len(jittery), dtype=bool)).warning()
    assert "not at rows 300, 301, 302, 303, 304 and 15 more" in named
