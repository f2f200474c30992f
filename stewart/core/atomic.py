"""Atomic file writes: a file, or a folder of files, appears whole or not at all.

Each write goes to a temporary name beside its target and is renamed into place (a rename within one
file system is atomic), so an interrupted run, a full disk or an exception never leaves half a file
where a reader looks; a finished file that was there before stays until its replacement is whole.
"""

from __future__ import annotations

import os
import shutil
import tempfile
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import TYPE_CHECKING

if TYPE_CHECKING:  # a type alone: the compiled kernels' cache check writes through this module without pandas
    import pandas as pd


@contextmanager
def atomic_path(path: Path, *, sync: bool = False) -> Iterator[Path]:
    """A temporary path beside `path` to write to; renamed onto `path` when the block completes, removed if
    it raises. `sync` flushes the file to disk before the rename (a dataset that must survive a power cut)."""
    path.parent.mkdir(parents=True, exist_ok=True)
    partial = path.with_name(f".{path.name}.{os.getpid()}.partial")
    try:
        yield partial
        if sync:
            with open(partial, "rb+") as written:
                os.fsync(written.fileno())
        partial.replace(path)
    finally:
        partial.unlink(missing_ok=True)


def write_text(path: Path, text: str) -> None:
    """`text` into `path`, atomically."""
    with atomic_path(path) as partial:
        partial.write_text(text)


TABLE_WRITERS = {".csv": "to_csv", ".parquet": "to_parquet"}


def write_table(frame: pd.DataFrame, path: Path) -> None:
    """`frame` as CSV or Parquet by `path`'s extension, without its index, atomically."""
    if path.suffix not in TABLE_WRITERS:
        raise ValueError(f"{path}: the output must be .csv or .parquet, got {path.suffix or 'no extension'}")
    with atomic_path(path) as partial:
        getattr(frame, TABLE_WRITERS[path.suffix])(partial, index=False)


@contextmanager
def staged(out: Path) -> Iterator[Path]:
    """A scratch folder whose files land in `out` (each atomically) only if the block completes: a failure
    writes nothing there. Files of `out` that the block does not write are kept."""
    with tempfile.TemporaryDirectory() as tmp:
        staging = Path(tmp)
        yield staging
        for item in staging.iterdir():
            with atomic_path(out / item.name) as partial:
                shutil.copyfile(item, partial)


@contextmanager
def replaced_folder(out: Path) -> Iterator[Path]:
    """A new folder beside `out` to fill; it replaces `out` whole when the block completes, and is removed if
    the block raises, leaving any earlier `out` as it was."""
    out.parent.mkdir(parents=True, exist_ok=True)
    staging = Path(tempfile.mkdtemp(dir=out.parent, prefix=f".{out.name}-"))
    try:
        yield staging
        if out.exists():
            shutil.rmtree(out)
        staging.rename(out)
    except BaseException:
        shutil.rmtree(staging, ignore_errors=True)
        raise
