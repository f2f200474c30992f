"""`stewart-fk` as a command: rows with missing values skipped, listed and left empty on request."""

import numpy as np
import pandas as pd

from stewart.commands import fk as fk_command
from tests.conftest import POSE_ATOL, as_log, run_command


def test_rows_with_missing_values_are_skipped_listed_and_left_empty_on_request(motion, tmp_path, monkeypatch, capsys):
    legs, truth, dt = motion
    log = as_log(legs, dt)
    log.loc[[3, 9], "dL1"] = np.nan
    log.to_parquet(tmp_path / "legs.parquet")
    argv = [f"input={tmp_path / 'legs.parquet'}", f"out={tmp_path / 'poses.parquet'}", "solver=newton", "nan=skip"]
    run_command(fk_command.main, monkeypatch, *argv)
    assert "2 skipped (rows 3, 9)" in capsys.readouterr().out
    out = pd.read_parquet(tmp_path / "poses.parquet")
    assert len(out) == len(log)
    assert list(np.flatnonzero(out["skipped"])) == [3, 9]
    assert out.loc[[3, 9], "x"].isna().all()
    kept = ~out["skipped"].to_numpy()
    np.testing.assert_allclose(out.loc[kept, "x"], truth[kept, 0], atol=POSE_ATOL)
    assert not list(tmp_path.glob(".*partial"))  # written whole
