"""MLflow models: every run's network as an MLflow pyfunc model, its dataset as an MLflow input, and the registry.

    stewart-register run=<run id>                                  # as stewart-fk, alias champion
    stewart-register run=<run id> name=my-platform alias=candidate

The pyfunc's ``predict`` takes a DataFrame of the run's input channels (columns
named as :data:`stewart.channels.INPUT_NAMES`, in m, m/s and m/s²), its rows the
consecutive time steps of ONE sequence, and returns the 18 target channels
(:data:`stewart.channels.TARGET_NAMES`, SI units): the normalisers are inside.
Loading one needs this package installed (``pip install -e .``), as its pip
requirements say.
"""

from __future__ import annotations

import json
from importlib import metadata
from pathlib import Path

import mlflow
import numpy as np
import pandas as pd
from mlflow.data.code_dataset_source import CodeDatasetSource
from mlflow.data.meta_dataset import MetaDataset
from mlflow.entities.model_registry import ModelVersion
from mlflow.models import infer_signature
from omegaconf import DictConfig

from stewart import channels
from stewart.channels import INPUT_NAMES, INPUT_SETS, TARGET_NAMES
from stewart.cli import hydra_command
from stewart.data import Dataset
from stewart.fk import LearnedFK
from stewart.model import ForwardKinematicsModel, load_checkpoint
from stewart.settings import RegisterSpec
from stewart.tracking import LoggerSpec, get_run

MODEL_NAME = "model"  # the logged model's name in its run: runs:/<run id>/model
EXAMPLE_STEPS = 5  # rows of the input example logged with each model
# What loading the pyfunc imports; pinned to this environment's versions so MLflow need not infer them.
REQUIREMENTS = ("mlflow", "torch", "lightning", "numpy", "pandas", "numba", "hydra-core", "omegaconf")


def input_columns(model: ForwardKinematicsModel) -> list[str]:
    """The input channel names `model` reads, in order."""
    return list(INPUT_NAMES[INPUT_SETS[model.inputs]])


class ForwardKinematicsPyfunc(mlflow.pyfunc.PythonModel):
    """A trained network as an MLflow pyfunc: a DataFrame of one sequence's input channels -> its 18 targets."""

    def load_context(self, context: mlflow.pyfunc.PythonModelContext) -> None:
        self.fk = LearnedFK(load_checkpoint(context.artifacts["checkpoint"]))

    def predict(
        self, context: mlflow.pyfunc.PythonModelContext, model_input: pd.DataFrame, params: dict | None = None
    ) -> pd.DataFrame:
        return predict_frame(self.fk, pd.DataFrame(model_input))


def predict_frame(fk: LearnedFK, frame: pd.DataFrame) -> pd.DataFrame:
    """One sequence's input channels (T rows) -> its targets (T rows × 18, SI) through ``LearnedFK.predict``;
    a clear error for missing channels or non-finite values."""
    columns = input_columns(fk.model)
    missing = [c for c in columns if c not in frame.columns]
    if missing:
        raise ValueError(f"the model reads columns {columns}; missing {missing}")
    inputs = frame[columns].to_numpy(dtype=np.float64)
    if not np.isfinite(inputs).all():
        raise ValueError(f"non-finite input in row {int(np.flatnonzero(~np.isfinite(inputs).all(axis=1))[0])}")
    legs = channels.split(inputs[None]) if fk.takes_rates else (inputs[None],)
    return pd.DataFrame(channels.join(*fk.predict(*legs))[0], columns=list(TARGET_NAMES), index=frame.index)


def requirements() -> list[str]:
    """Pinned pip requirements of the pyfunc, from this environment."""
    return [f"{name}=={metadata.version(name)}" for name in REQUIREMENTS]


def log_model(checkpoint: Path, model: ForwardKinematicsModel, dataset: Dataset) -> str:
    """Log the checkpoint's network (`model`, loaded from it) as the active run's MLflow model, with a signature
    and an input example (the first steps of a test trajectory); return its model URI."""
    fk = LearnedFK(model)
    inputs, _ = dataset.fetch(dataset.splits["test"][:1])
    example = pd.DataFrame(inputs[0, :EXAMPLE_STEPS][:, INPUT_SETS[fk.model.inputs]], columns=input_columns(fk.model))
    signature = infer_signature(example, predict_frame(fk, example))
    info = mlflow.pyfunc.log_model(
        name=MODEL_NAME,
        python_model=ForwardKinematicsPyfunc(),
        artifacts={"checkpoint": str(checkpoint)},
        signature=signature,
        input_example=example,
        pip_requirements=requirements(),
    )
    return info.model_uri


def log_dataset(dataset: Dataset) -> None:
    """Log the run's dataset as an MLflow input: its fingerprint (the cache key's hash), what generated it
    (platform, trajectory process, data config, seed) and its split sizes."""
    key = dataset.key
    source = CodeDatasetSource(tags={name: json.dumps(value, sort_keys=True) for name, value in key.items()})
    name = f"{dataset.process.name}-{dataset.spec.n_trajectories}x{dataset.spec.n_steps}-seed{dataset.seed}"
    sizes = {f"{split}_trajectories": str(len(indices)) for split, indices in dataset.splits.items()}
    mlflow.log_input(MetaDataset(source, name=name, digest=dataset.fingerprint), context="training", tags=sizes)


def register(logger: LoggerSpec, run_id: str, name: str, alias: str | None) -> ModelVersion:
    """Register run `run_id`'s MLflow model as a new version of `name`, and point `alias` at it."""
    experiment = get_run(logger, run_id).info.experiment_id
    client = mlflow.MlflowClient(logger.uri)
    logged = client.search_logged_models([experiment], filter_string=f"source_run_id = '{run_id}'")
    if not any(m.name == MODEL_NAME for m in logged):
        raise LookupError(
            f"run {run_id} has no MLflow model (it was trained before runs logged one): train it again, or"
            f" register a newer run"
        )
    version = mlflow.register_model(f"runs:/{run_id}/{MODEL_NAME}", name)
    if alias:
        client.set_registered_model_alias(name, alias, version.version)
    return version


@hydra_command("stewart-register", config_name="register")
def main(cfg: DictConfig) -> None:
    """Register a run's model; print the version and the URI to load it by."""
    spec = RegisterSpec.from_config(cfg)
    version = register(spec.logger, spec.run, spec.name, spec.alias)
    uri = model_uri(spec.name, spec.alias, version)
    print(f"registered run {spec.run} as {spec.name} version {version.version}: {uri}")


def model_uri(name: str, alias: str | None, version: ModelVersion) -> str:
    """The registry URI of `version`: by its alias, else by its number."""
    return f"models:/{name}@{alias}" if alias else f"models:/{name}/{version.version}"


if __name__ == "__main__":
    main()
