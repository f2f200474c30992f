"""A user's log of leg lengths, as ``stewart-fk`` reads it: its columns, read and checked without the solvers,
so a bad log is answered before torch loads.

The log (CSV or Parquet) has a time column ``t`` (s, increasing, evenly spaced) and the leg lengths
``L1``…``L6`` (m), optionally their rates ``dL1``…``dL6`` and accelerations ``ddL1``…``ddL6``.
"""

from __future__ import annotations

import itertools
import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pandas as pd

from stewart.core import channels
from stewart.core.errors import CorruptFileError
from stewart.core.sampling import DT_RTOL

LENGTHS = list(channels.INPUT_NAMES[channels.POSE])


RATES = list(channels.INPUT_NAMES[channels.RATE])


ACCELS = list(channels.INPUT_NAMES[channels.ACCELERATION])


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
    irregular = np.abs(steps - dt) > DT_RTOL * dt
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


def segments(kept: np.ndarray) -> list[slice]:
    """The runs of consecutive kept rows (a mask (n,)), as slices into the kept rows alone."""
    bounds = np.flatnonzero(np.diff(np.flatnonzero(kept)) != 1) + 1
    edges = [0, *bounds.tolist(), int(kept.sum())]
    return [slice(a, b) for a, b in itertools.pairwise(edges) if b > a]


MIN_INCREMENTS = 20  # non-zero length increments a log needs before its encoder step is read from them
STEP_TOLERANCE = 0.05  # of a step: how far an increment may stray from a whole number of steps (a log's digits)
MAX_DIVISOR = 8  # the step is the smallest move (or change of one) or a fraction 1/2 … 1/MAX_DIVISOR of it
LEAD_ROWS = 200  # kept rows at a log's start whose step the rest is held to, where the whole log has none
NAMED_ROWS = 5  # rows a warning names before it counts the rest


@dataclass(frozen=True)
class EncoderReading:
    """What a log's lengths say of the encoder: its step (µm), if every increment is a whole number of one, and
    the noise on the lengths (µm rms, from their fourth differences) either way."""

    step_um: float | None
    noise_um: float
    lead_step_um: float | None = None  # the step of the log's first LEAD_ROWS, where the whole log has none
    off_rows: tuple[int, ...] = ()  # the log's rows whose increment is no whole number of lead_step_um

    @property
    def equivalent_step_um(self) -> float:
        """The step the log reads as: its own, or for a log with none the step whose rounding noise is its
        noise (a uniform rounding of step q has rms q / √12)."""
        return self.step_um if self.step_um is not None else self.noise_um * math.sqrt(12.0)

    def describe(self) -> str:
        """One phrase for the command's output."""
        if self.step_um is not None:
            return f"the log's encoder step is {self.step_um:.4g} µm"
        return (
            f"the log shows no encoder step; its noise, {self.noise_um:.3g} µm rms, reads as a"
            f" {self.equivalent_step_um:.3g} µm step"
        )

    def warning(self) -> str | None:
        """One line for stderr where the log starts in whole steps and then leaves them, naming the rows."""
        if self.lead_step_um is None or not self.off_rows:
            return None
        named = ", ".join(str(r) for r in self.off_rows[:NAMED_ROWS])
        more = f" and {len(self.off_rows) - NAMED_ROWS} more" if len(self.off_rows) > NAMED_ROWS else ""
        return (
            f"the log's lengths move in whole steps of {self.lead_step_um:.4g} µm, but not at rows {named}{more}"
            " (a step that changes, as two encoders or a re-zeroed axis give, or moves by a fraction of a count):"
            " its noise level is used instead"
        )


def read_encoder(lengths: np.ndarray, kept: np.ndarray) -> EncoderReading:
    """The encoder step and noise of a log's lengths (n, 6) m at its `kept` rows (a mask (n,)), read from the
    increments between consecutive kept rows: an encoder counts whole steps, so the step is the largest q that
    every increment is a whole number of (the smallest increment or change of one, or a fraction of it), to
    STEP_TOLERANCE. Where the whole log has none but its first LEAD_ROWS kept rows do, the rows that leave it are
    named (:meth:`EncoderReading.warning`)."""
    rows = np.flatnonzero(kept)
    runs = [rows[part] for part in segments(kept)]
    fourth = np.concatenate([np.diff(lengths[run], n=4, axis=0) for run in runs if len(run) > 4] or [np.zeros((0, 6))])
    # white noise of rms σ gives fourth differences of rms √70 σ; smooth motion at the log's rate adds far less
    spread = np.median(np.abs(fourth - np.median(fourth, axis=0)), axis=0) if len(fourth) else np.zeros(6)
    noise_um = float(np.median(1.4826 * spread / math.sqrt(70.0))) / 1e-6
    step = _common_step(lengths, runs)
    if step is not None:
        return EncoderReading(step / 1e-6, noise_um)
    lead = _common_step(lengths, [runs[0][:LEAD_ROWS]] if runs else [])
    if lead is None:
        return EncoderReading(None, noise_um)
    off = []
    for run in runs:
        counts = np.diff(lengths[run], axis=0) / lead
        off += list(run[1:][(np.abs(counts - np.round(counts)) > STEP_TOLERANCE).any(axis=1)])
    return EncoderReading(None, noise_um, lead / 1e-6, tuple(int(r) for r in off))


def _common_step(lengths: np.ndarray, runs: list[np.ndarray]) -> float | None:
    """The largest step (m) that every increment of `lengths` (n, 6) along each run of row indices is a whole
    number of, or None (too few moves, or none fits)."""
    increments = np.concatenate([np.diff(lengths[run], axis=0).ravel() for run in runs if len(run) > 1] or [[]])
    # where the motion moves many counts a row, the increments' own differences still move by one or two
    changes = np.concatenate([np.diff(lengths[run], n=2, axis=0).ravel() for run in runs if len(run) > 2] or [[]])
    moved = np.abs(increments[np.abs(increments) > 1e-12])  # m: below this, a float's rounding of a length
    if len(moved) < MIN_INCREMENTS:
        return None
    bends = np.abs(changes[np.abs(changes) > 1e-12])
    smallest = min(moved.min(), bends.min()) if len(bends) else moved.min()
    for divisor in range(1, MAX_DIVISOR + 1):
        counts = moved / (smallest / divisor)
        if np.abs(counts - np.round(counts)).max() <= STEP_TOLERANCE:
            return smallest / divisor
    return None
