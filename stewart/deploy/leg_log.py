"""A user's log of leg lengths, as ``stewart-fk`` reads it: its columns, read and checked without the solvers,
so a bad log is answered before torch loads.

The log (CSV or Parquet) has a time column ``t`` (s, increasing, evenly spaced) and the leg lengths
``L1``…``L6`` (m), optionally their rates ``dL1``…``dL6`` and accelerations ``ddL1``…``ddL6``.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pandas as pd

from stewart.core import channels
from stewart.core.errors import CorruptFileError

LENGTHS = list(channels.INPUT_NAMES[channels.POSE])


RATES = list(channels.INPUT_NAMES[channels.RATE])


ACCELS = list(channels.INPUT_NAMES[channels.ACCELERATION])


REGULAR_RTOL = 1e-3  # how far a time step may stray from the median step before the log counts as irregular


def read_log(path: Path) -> pd.DataFrame:
    """The log at `path` (.csv or .parquet); a clear error for a missing, unreadable or foreign file."""
    if not path.is_file():
        raise FileNotFoundError(f"no log file {path}")
    readers = {".csv": pd.read_csv, ".parquet": pd.read_parquet}
    if path.suffix not in readers:
        raise ValueError(f"{path}: a log must be .csv or .parquet, got {path.suffix or 'no extension'}")
    try:
        return readers[path.suffix](path)
    except Exception as error:  # each reader fails its own way on a damaged file
        raise CorruptFileError(f"{path} is not a readable {path.suffix[1:]} file ({error})") from error


def check_log(log: pd.DataFrame, nan: str) -> tuple[np.ndarray, float, bool]:
    """Validate a log: (rows kept, as a mask; the time step in s; whether it has rates and accelerations).

    Missing columns, a partial set of rates, an unsorted or irregular ``t`` and (``nan=stop``) a missing
    value are errors that name the first offending row.
    """
    missing = [c for c in ["t", *LENGTHS] if c not in log.columns]
    if missing:
        raise ValueError(f"the log lacks columns {missing}: it needs t and {', '.join(LENGTHS)}")
    given = [c for c in RATES + ACCELS if c in log.columns]
    if given and len(given) != len(RATES + ACCELS):
        absent = [c for c in RATES + ACCELS if c not in log.columns]
        raise ValueError(f"the log has some rate columns but lacks {absent}: give all of dL1…ddL6, or none")
    if len(log) < 3:
        raise ValueError(f"the log has {len(log)} rows: at least 3 are needed")
    t = log["t"].to_numpy(dtype=np.float64)
    if np.isnan(t).any():
        raise ValueError(f"row {int(np.flatnonzero(np.isnan(t))[0])} has no time t")
    steps = np.diff(t)
    if (steps <= 0).any():
        row = int(np.flatnonzero(steps <= 0)[0]) + 1
        raise ValueError(f"t is not increasing: row {row} (t = {t[row]}) follows t = {t[row - 1]}")
    dt = float(np.median(steps))
    irregular = np.abs(steps - dt) > REGULAR_RTOL * dt
    if irregular.any():
        row = int(np.flatnonzero(irregular)[0]) + 1
        raise ValueError(f"t is not evenly spaced: row {row} is {steps[row - 1]:.6g} s after the last, not {dt:.6g} s")
    values = log[[*LENGTHS, *given]].to_numpy(dtype=np.float64)
    bad = ~np.isfinite(values).all(axis=1)
    if bad.any() and nan == "stop":
        raise ValueError(
            f"{int(bad.sum())} row(s) have missing values, the first row {int(np.flatnonzero(bad)[0])}:"
            " fix them, or pass nan=skip to leave them out"
        )
    return ~bad, dt, bool(given)
