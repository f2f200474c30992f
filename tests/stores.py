"""The checkout's own stores, which `make test` must leave as it found them (tests/conftest.py checks them at the
end of the run): MLflow's default sqlite file and artifact folder, and Optuna's default storage."""

from __future__ import annotations

from pathlib import Path
from urllib.parse import urlparse

from stewart.study.spec import DEFAULT_STORAGE
from stewart.tracking.spec import LoggerSpec

Snapshot = dict[str, tuple[tuple[str, int, int], ...]]


def user_stores() -> tuple[Path, ...]:
    """The default stores a user's commands write into, as the configs' defaults name them."""
    default = LoggerSpec(tracking_uri=None, artifact_location=None, experiment_name="stewart")
    sqlite = [uri.removeprefix("sqlite:///") for uri in (default.uri, DEFAULT_STORAGE) if uri.startswith("sqlite:///")]
    return (*(Path(p) for p in sqlite), Path(urlparse(default.artifacts).path))


def snapshot(paths: tuple[Path, ...]) -> Snapshot:
    """Each path's files (the path itself, or every file under a folder) as (name, size, mtime ns); () if absent."""
    found: Snapshot = {}
    for path in paths:
        files = [path] if path.is_file() else sorted(p for p in path.rglob("*") if p.is_file())
        found[str(path)] = tuple((str(f), f.stat().st_size, f.stat().st_mtime_ns) for f in files)
    return found


def changed(before: Snapshot, after: Snapshot) -> list[str]:
    """The stores whose files differ between two snapshots: written, created or removed."""
    return [path for path in after if before.get(path) != after[path]]
