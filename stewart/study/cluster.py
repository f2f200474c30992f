"""Sweep workers on many hosts through submitit (``stewart-sweep … --submit N``): N jobs, each the same
``stewart-sweep`` command, each a worker on one shared Optuna storage (PostgreSQL across hosts), claiming the
study's points one at a time as workers on one host do. ``cluster="slurm"`` submits them with ``sbatch``;
``"local"`` runs them as processes here, to try the recipe (and to test it)."""

from __future__ import annotations

import sys
from collections.abc import Mapping, Sequence
from pathlib import Path

CLUSTERS = ("slurm", "local")


def worker_command(sweep: Path, storage: str, overrides: Sequence[str]) -> list[str]:
    """The command each job runs: one sweep worker on `storage`."""
    return [sys.executable, "-m", "stewart.commands.sweep", str(sweep), "--storage", storage, *overrides]


def submit_workers(
    sweep: Path,
    storage: str,
    jobs: int,
    overrides: Sequence[str],
    folder: Path,
    cluster: str = "slurm",
    parameters: Mapping[str, object] | None = None,
) -> list:
    """Submit `jobs` sweep workers through submitit (its logs and job files in `folder`); `parameters` go to the
    executor (``timeout_min``, ``slurm_partition``, …). Returns the submitit jobs."""
    if cluster not in CLUSTERS:
        raise ValueError(f"--cluster must be one of {CLUSTERS}, got {cluster!r}")
    try:
        import submitit
    except ImportError as error:
        raise ImportError("--submit needs submitit: pip install -e '.[cluster]'") from error
    executor = submitit.AutoExecutor(folder=folder, cluster=cluster)
    executor.update_parameters(**({"timeout_min": 24 * 60} | dict(parameters or {})))
    command = submitit.helpers.CommandFunction(worker_command(sweep, storage, overrides))
    return [executor.submit(command) for _ in range(jobs)]
