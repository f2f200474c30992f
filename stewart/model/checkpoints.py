"""Loading a trained model: from a checkpoint file, an MLflow run id or a registered model's URI."""

from __future__ import annotations

import pickle
from pathlib import Path

import mlflow
import torch

from stewart.core.errors import CorruptFileError, one_line
from stewart.model.module import ForwardKinematicsModel
from stewart.model.specs import NETWORKS, own_fields
from stewart.tracking.spec import LoggerSpec
from stewart.tracking.store import (
    BEST,
    CHECKPOINTS,
    LEGACY_VALUES,
    get_run,
    is_checkpoint,
    resolve_reference,
)


def load_checkpoint(path: str | Path) -> ForwardKinematicsModel:
    """The model of a checkpoint file, on the CPU; hyperparameters it predates at their LEGACY_VALUES (its model's
    at :func:`stewart.model.specs.own_fields`).
    CorruptFileError if the file is not a whole checkpoint of this project."""
    try:
        stored = torch.load(path, map_location="cpu", weights_only=False)["hyper_parameters"]
    except (RuntimeError, EOFError, OSError, KeyError, pickle.UnpicklingError) as error:
        raise CorruptFileError(f"{path} is not a readable checkpoint ({one_line(error)})") from error
    legacy = {"inputs": LEGACY_VALUES["data"]["inputs"], "sensor": LEGACY_VALUES["sensor"]}
    missing = {key: value for key, value in legacy.items() if key not in stored}
    model = own_fields(stored["model"])
    return ForwardKinematicsModel.load_from_checkpoint(path, map_location="cpu", model=model, **missing)


def load_model(reference: str, logger: LoggerSpec) -> ForwardKinematicsModel:
    """A model from a checkpoint path, or from the best checkpoint of an MLflow run id or of the source run of a
    registered model (``models:/stewart-fk@champion``, ``models:/stewart-fk/3``)."""
    resolved = resolve_reference(logger, reference)
    if is_checkpoint(resolved):
        return load_checkpoint(resolved)
    run_id = resolved
    learner = get_run(logger, run_id).data.params.get("model.name", "lstm")
    if learner not in NETWORKS:
        raise ValueError(
            f"run {run_id} fitted a causal filter (model={learner}), not a pose network: give it as a filter run"
        )
    return load_checkpoint(mlflow.artifacts.download_artifacts(run_id=run_id, artifact_path=f"{CHECKPOINTS}/{BEST}"))
