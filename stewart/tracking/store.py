"""The store (its experiment and the locks that build it), the provenance tags every run carries, and reading a
run back. Where the store is: `stewart.tracking.spec`."""

from __future__ import annotations

import functools
import logging
import platform as host
import zlib
from collections.abc import Iterator, Mapping
from contextlib import contextmanager
from importlib.metadata import version
from pathlib import Path
from typing import Any

import mlflow
import sqlalchemy
from filelock import FileLock
from mlflow.entities import Run
from mlflow.exceptions import MlflowException
from omegaconf import DictConfig, OmegaConf

from stewart.core.provenance import git_state
from stewart.tracking.spec import LoggerSpec

log = logging.getLogger(__name__)


# Config keys added after the first runs were logged, at the values that reproduce those runs: a stored
# config or checkpoint without them was trained this way (exact 18-channel inputs, zero initial state, …).
LEGACY_VALUES: dict[str, dict[str, Any]] = {
    "data": {"burn_in": 0, "inputs": "lengths_rates_accels"},
    "sensor": {"name": "ideal"},
    "trainer": {"max_steps": None, "accelerator": "cpu", "devices": "auto", "precision": None},
    "eval": {"figures": True, "suite_trajectories": None},
}


# Marks the experiment as model training. MLflow 3's UI still opens it in its GenAI view, which hides training
# runs' metrics, unless the URL asks for the model-training view: ui_link.
UI_TAGS = {"mlflow.experimentKind": "custom_model_development"}
UI_URL = "http://127.0.0.1:5000"  # where `mlflow ui` serves by default

MODEL_NAME = "model"  # a run's logged MLflow model, by name: runs:/<run id>/model
CHECKPOINTS = "checkpoints"  # a run's checkpoint files, under its artifacts (and in its local folder)
LAST, BEST = "last.ckpt", "best.ckpt"


def experiment_id(logger: LoggerSpec) -> str:
    """The id of `logger`'s experiment, created with its artifact root if it does not exist yet (the store too)."""
    store_ready(logger.uri)
    mlflow.set_tracking_uri(logger.uri)
    found = mlflow.get_experiment_by_name(logger.experiment_name)
    if found is not None:
        return found.experiment_id
    try:
        return mlflow.create_experiment(logger.experiment_name, artifact_location=logger.artifacts, tags=UI_TAGS)
    except MlflowException:  # created meanwhile by another worker
        return mlflow.get_experiment_by_name(logger.experiment_name).experiment_id


@contextmanager
def database_lock(url: str, name: str) -> Iterator[None]:
    """Held by one process at a time, on any host, for the database at `url` and the purpose `name`: a file
    lock beside a sqlite file (``<file>.<name>.lock``), a session advisory lock on PostgreSQL, none elsewhere.

    MLflow and Optuna build a new database's tables on first use with no lock, so processes starting at once
    on a fresh one collide ("duplicate column name", "table … already exists"); the sweep prepares a study
    under one too."""
    backend = url.split(":", 1)[0].split("+", 1)[0]
    if backend == "sqlite":
        database = Path(url.removeprefix("sqlite:///"))
        database.parent.mkdir(parents=True, exist_ok=True)
        with FileLock(f"{database}.{name}.lock"):
            yield
    elif backend == "postgresql":
        key = zlib.crc32(f"stewart:{name}".encode())
        engine = sqlalchemy.create_engine(url, poolclass=sqlalchemy.pool.NullPool)
        try:
            with engine.connect() as connection:
                connection.execute(sqlalchemy.text("SELECT pg_advisory_lock(:key)"), {"key": key})
                try:
                    yield
                finally:
                    connection.execute(sqlalchemy.text("SELECT pg_advisory_unlock(:key)"), {"key": key})
        finally:
            engine.dispose()
    else:
        yield


@functools.cache
def store_ready(uri: str) -> None:
    """Create or migrate the MLflow store at `uri` once, whatever other processes do (:func:`database_lock`)."""
    with database_lock(uri, "create"):
        mlflow.MlflowClient(uri).search_experiments(max_results=1)


def flatten(cfg: Mapping[str, Any], prefix: str = "") -> dict[str, str]:
    """Nested config -> {"data.n_trajectories": "100", …}, every leaf as a string (MLflow params)."""
    flat: dict[str, str] = {}
    for key, value in cfg.items():
        name = f"{prefix}{key}"
        if isinstance(value, Mapping):
            flat |= flatten(value, f"{name}.")
        else:
            flat[name] = str(value)
    return flat


def run_tags(preset: str) -> dict[str, str]:
    """Provenance tags every run carries."""
    state = git_state()
    return {
        "git_commit": state.commit,
        "git_dirty": str(state.dirty),
        "experiment_preset": preset,
        "host": host.node(),
        "torch_version": version("torch"),
    }


def get_run(spec: LoggerSpec, run_id: str) -> Run:
    """The run `run_id`; a clear error if this store has none."""
    mlflow.set_tracking_uri(spec.uri)
    try:
        return mlflow.get_run(run_id)
    except MlflowException as error:
        raise LookupError(f"no MLflow run {run_id!r} in {spec.uri}") from error


FILE_KINDS = {".ckpt": "checkpoint", ".npz": "filter"}  # what a file given in place of a run holds, by suffix


def is_checkpoint(reference: str) -> bool:
    """Whether `reference` names a checkpoint file (a .ckpt path, or any existing path) rather than a run id."""
    return Path(reference).suffix == ".ckpt" or Path(reference).exists()


def resolve_reference(spec: LoggerSpec, reference: str) -> str:
    """What `reference` names, checked before anything loads it: a file (a checkpoint, a saved filter) as it is,
    or the id of the run behind a run id or a registered model's URI. FileNotFoundError or LookupError, naming
    it, if there is none."""
    path = Path(reference)
    if is_checkpoint(reference) or path.suffix in FILE_KINDS:
        if not path.is_file():
            raise FileNotFoundError(f"no {FILE_KINDS.get(path.suffix, 'checkpoint')} file {reference}")
        return reference
    run_id = source_run(spec, reference)
    get_run(spec, run_id)
    return run_id


def source_run(spec: LoggerSpec, reference: str) -> str:
    """The run id behind `reference`: a run id as it is, or the source run of a registered model version,
    ``models:/<name>@<alias>`` or ``models:/<name>/<version>``; a clear error if the registry has none."""
    if not reference.startswith("models:/"):
        return reference
    name, by_alias, alias = reference.removeprefix("models:/").partition("@")
    client = mlflow.MlflowClient(spec.uri)
    try:
        if by_alias:
            version = client.get_model_version_by_alias(name, alias)
        else:
            name, _, number = name.partition("/")
            version = client.get_model_version(name, number)
    except MlflowException as error:
        raise LookupError(f"no registered model {reference} in {spec.uri}") from error
    return str(version.run_id)


def stored_config(spec: LoggerSpec, run_id: str) -> DictConfig:
    """The resolved ``config.yaml`` logged with run `run_id`; keys it predates at their LEGACY_VALUES."""
    get_run(spec, run_id)
    cfg = OmegaConf.create(mlflow.artifacts.load_text(f"runs:/{run_id}/config.yaml"))
    if not isinstance(cfg, DictConfig):
        raise ValueError(f"run {run_id} has no config mapping in config.yaml")
    return OmegaConf.merge(OmegaConf.create(LEGACY_VALUES), cfg)


def ui_link(experiment_id: str, base: str = UI_URL) -> str:
    """The MLflow UI's page of an experiment's runs, in its Model training view."""
    return f"{base}/#/experiments/{experiment_id}/runs?workflowType=machine_learning"
