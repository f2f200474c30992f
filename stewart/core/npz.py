"""Datasets on disk: atomic, verified ``.npz`` files for the cache and for export.

Writes go to a temporary file beside the target and are renamed into place, so an
interrupted run leaves no half-written file. Large arrays can be streamed in
chunks along their first axis, so a file may be far bigger than memory. Zip's
CRC-32 on every member detects a corrupt file when it is read.
"""

from __future__ import annotations

import json
import zipfile
from collections.abc import Iterable, Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from stewart.core.atomic import atomic_path
from stewart.core.errors import CorruptFileError


@dataclass(frozen=True)
class Chunked:
    """An array of `shape` and `dtype` that arrives as consecutive chunks along axis 0."""

    shape: tuple[int, ...]
    dtype: np.dtype
    chunks: Iterable[np.ndarray]


def write_npz(path: Path, arrays: Mapping[str, np.ndarray | Chunked], meta: Mapping[str, Any] | None = None) -> None:
    """Write `arrays` (and `meta` as JSON under the key ``meta``) to `path` atomically, uncompressed."""
    with (
        atomic_path(path, sync=True) as partial,
        zipfile.ZipFile(partial, "w", zipfile.ZIP_STORED, allowZip64=True) as archive,
    ):
        if meta is not None:
            _write_member(archive, "meta", np.array(json.dumps(meta, sort_keys=True)))
        for name, value in arrays.items():
            _write_member(archive, name, value)


def _write_member(archive: zipfile.ZipFile, name: str, value: np.ndarray | Chunked) -> None:
    with archive.open(f"{name}.npy", "w", force_zip64=True) as member:
        if isinstance(value, np.ndarray):
            np.save(member, value, allow_pickle=False)
            return
        dtype = np.dtype(value.dtype)
        header = {"descr": np.lib.format.dtype_to_descr(dtype), "fortran_order": False, "shape": value.shape}
        np.lib.format.write_array_header_2_0(member, header)
        rows = 0
        for chunk in value.chunks:
            block = np.ascontiguousarray(chunk, dtype=dtype)
            if block.shape[1:] != value.shape[1:]:
                raise ValueError(f"{name}: chunk of shape {block.shape} does not fit an array of shape {value.shape}")
            member.write(block.data)
            rows += block.shape[0]
        if rows != value.shape[0]:
            raise ValueError(f"{name}: chunks gave {rows} rows, expected {value.shape[0]}")


def read_npz(path: Path) -> tuple[dict[str, np.ndarray], dict[str, Any]]:
    """Every array in `path` and its meta dict; raises CorruptFileError if any member is damaged."""
    try:
        with np.load(path, allow_pickle=False) as archive:
            arrays = {name: archive[name] for name in archive.files}
        meta = json.loads(str(arrays.pop("meta"))) if "meta" in arrays else {}
    except (OSError, ValueError, KeyError, EOFError, zipfile.BadZipFile, json.JSONDecodeError) as error:
        raise CorruptFileError(f"{path}: {type(error).__name__}: {error}") from error
    return arrays, meta
