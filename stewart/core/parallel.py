"""Running a row-wise compiled kernel on several threads."""

from __future__ import annotations

import itertools
from collections.abc import Callable
from concurrent.futures import ThreadPoolExecutor
from typing import Any

import numpy as np

from stewart.core.provenance import usable_cores

# Rows below which a batch runs on the calling thread: starting threads costs
# more than it saves.
MIN_ROWS_PER_THREAD = 4096


def run_rows(
    kernel: Callable[..., None], rows: tuple[np.ndarray, ...], *constants: Any, min_rows: int = MIN_ROWS_PER_THREAD
) -> None:
    """Call `kernel(*rows, *constants)`, split by rows across threads when the batch is large.

    `kernel` must treat each row (first axis) independently and release the GIL
    (numba ``nogil=True``), so chunks give results identical to one call. Each
    thread gets at least `min_rows` rows. A fresh pool each call keeps this safe
    under fork.
    """
    n = rows[0].shape[0]
    workers = min(usable_cores(), n // min_rows) if n >= 2 * min_rows else 1
    if workers <= 1:
        kernel(*rows, *constants)
        return
    bounds = np.linspace(0, n, workers + 1).astype(int)
    with ThreadPoolExecutor(max_workers=workers) as pool:
        futures = [pool.submit(kernel, *(r[lo:hi] for r in rows), *constants) for lo, hi in itertools.pairwise(bounds)]
        for future in futures:
            future.result()
