"""A user's log of leg lengths: read, and checked before any solver runs, each fault named."""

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
