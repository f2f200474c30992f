"""A benchmark's rows, how they are timed and printed: every suite's table has the same five columns."""

from __future__ import annotations

import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numpy as np
import pandas as pd

from stewart.core.tables import markdown


@dataclass(frozen=True)
class Row:
    """One benchmark line: what was measured, our figure, a reference beside it, and the goal."""

    measurement: str
    unit: str
    value: float
    reference: str
    goal: str


def median_seconds(work: Callable[[], object], repeats: int) -> float:
    work()  # warm-up: compilation, thread start
    times = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        work()
        times.append(time.perf_counter() - t0)
    return float(np.median(times))


def markdown_table(rows: Sequence[Row]) -> str:
    """The rows as a Markdown table, values to 3 significant figures."""
    frame = pd.DataFrame(
        [(r.measurement, r.unit, f"{r.value:.3g}", r.reference, r.goal) for r in rows],
        columns=["measurement", "unit", "figure", "beside it", "goal"],
    )
    return markdown(frame)
