"""Every run's network as an MLflow pyfunc model, logged from code (``deploy/pyfunc_model.py``).

The pyfunc's ``predict`` takes a DataFrame of the run's input channels (columns
named as :data:`stewart.core.channels.INPUT_NAMES`, in m, m/s and m/s²), its rows the
consecutive time steps of ONE sequence, and returns the 18 target channels
(:data:`stewart.core.channels.TARGET_NAMES`, SI units): the normalisers are inside.
Loading one needs this package installed (``pip install -e .``), as its pip
requirements say.
"""

from __future__ import annotations

from importlib import metadata
from pathlib import Path

import mlflow
import numpy as np
import pandas as pd
from mlflow.models import infer_signature

from stewart.core import channels
from stewart.core.channels import INPUT_NAMES, INPUT_SETS, TARGET_NAMES
from stewart.data.dataset import Dataset
from stewart.model.checkpoints import load_checkpoint
from stewart.model.module import ForwardKinematicsModel
from stewart.solvers.learned import LearnedFK
from stewart.tracking.store import MODEL_NAME

MODEL_CODE = Path(__file__).with_name("pyfunc_model.py")  # what MLflow runs to build the pyfunc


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
        python_model=str(MODEL_CODE),
        artifacts={"checkpoint": str(checkpoint)},
        signature=signature,
        input_example=example,
        pip_requirements=requirements(),
    )
    return info.model_uri
