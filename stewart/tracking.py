"""MLflow: where runs are stored, and a run context that always ends FINISHED, FAILED or KILLED.

The default store is ``sqlite:///<project>/mlflow.db`` with artifacts under
``<project>/mlartifacts`` (MLflow 3 refuses the plain file store). The
``logger`` config group, or ``MLFLOW_TRACKING_URI``, points elsewhere.
"""

from __future__ import annotations

import os
import platform as host
from collections.abc import Iterator, Mapping
from contextlib import contextmanager
from dataclasses import dataclass
from pathlib import Path
from typing import Any, ClassVar

import mlflow
import torch
from mlflow.entities import Run
from mlflow.exceptions import MlflowException
from omegaconf import DictConfig, OmegaConf

from stewart.config import PROJECT_ROOT, Spec
from stewart.provenance import git_state

# Config keys added after the first runs were logged, at the values that reproduce those runs: a stored
# config or checkpoint without them was trained this way (exact 18-channel inputs, zero initial state, …).
LEGACY_VALUES: dict[str, dict[str, Any]] = {
    "data": {"burn_in": 0, "inputs": "lengths_rates_accels"},
    "sensor": {"name": "ideal"},
    "trainer": {"max_steps": None},
    "model": {"initial_state": "zero"},
}
# Without this tag the MLflow 3 UI opens an experiment in its GenAI view, which hides training runs' metrics.
UI_TAGS = {"mlflow.experimentKind": "custom_model_development"}


@dataclass
class LoggerSpec(Spec):
    """Where runs go (`logger` config group, conf/logger/mlflow.yaml); None picks the defaults below."""

    group: ClassVar[str] = "logger"

    tracking_uri: str | None
    artifact_location: str | None
    experiment_name: str

    @property
    def uri(self) -> str:
        """The tracking URI in force: the config key, then the environment, then the project's sqlite file."""
        return self.tracking_uri or os.environ.get("MLFLOW_TRACKING_URI") or f"sqlite:///{PROJECT_ROOT / 'mlflow.db'}"

    @property
    def artifacts(self) -> str:
        """Artifact root URI for experiments this creates."""
        return Path(self.artifact_location or PROJECT_ROOT / "mlartifacts").resolve().as_uri()

    def experiment_id(self) -> str:
        """The id of the experiment, created with the artifact root if it does not exist yet."""
        mlflow.set_tracking_uri(self.uri)
        found = mlflow.get_experiment_by_name(self.experiment_name)
        if found is not None:
            return found.experiment_id
        try:
            return mlflow.create_experiment(self.experiment_name, artifact_location=self.artifacts, tags=UI_TAGS)
        except MlflowException:  # created meanwhile by another worker
            return mlflow.get_experiment_by_name(self.experiment_name).experiment_id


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
        "torch_version": torch.__version__,
    }


@contextmanager
def tracked_run(
    spec: LoggerSpec,
    run_name: str | None = None,
    params: Mapping[str, str] | None = None,
    tags: Mapping[str, str] | None = None,
    run_id: str | None = None,
) -> Iterator[mlflow.ActiveRun]:
    """Start (or, with `run_id`, reopen) a run; it ends FINISHED, FAILED on an exception, KILLED on Ctrl-C.

    Lightning turns Ctrl-C into SystemExit, so any non-Exception counts as killed.
    """
    experiment = spec.experiment_id()
    if run_id is not None:
        get_run(spec, run_id)
    with mlflow.start_run(run_id=run_id, experiment_id=None if run_id else experiment, run_name=run_name) as run:
        if params:
            mlflow.log_params(dict(params))
        if tags:
            mlflow.set_tags(dict(tags))
        try:
            yield run
        except Exception:
            mlflow.end_run("FAILED")
            raise
        except BaseException:
            mlflow.end_run("KILLED")
            raise


def get_run(spec: LoggerSpec, run_id: str) -> Run:
    """The run `run_id`; a clear error if this store has none."""
    mlflow.set_tracking_uri(spec.uri)
    try:
        return mlflow.get_run(run_id)
    except MlflowException as error:
        raise LookupError(f"no MLflow run {run_id!r} in {spec.uri}") from error


def stored_config(spec: LoggerSpec, run_id: str) -> DictConfig:
    """The resolved ``config.yaml`` logged with run `run_id`; keys it predates at their LEGACY_VALUES."""
    get_run(spec, run_id)
    cfg = OmegaConf.create(mlflow.artifacts.load_text(f"runs:/{run_id}/config.yaml"))
    if not isinstance(cfg, DictConfig):
        raise ValueError(f"run {run_id} has no config mapping in config.yaml")
    return OmegaConf.merge(OmegaConf.create(LEGACY_VALUES), cfg)
