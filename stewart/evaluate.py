"""Evaluating a trained model: the paper's Tables 7-9 for any run or checkpoint, on any dataset.

stewart-evaluate run=<mlflow run id or checkpoint path> [dataset=<export .npz>] [out=DIR]
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import hydra
import numpy as np
import pandas as pd
from omegaconf import DictConfig

from stewart.channels import INPUT_NAMES, TARGET_NAMES
from stewart.config import CONF_DIR
from stewart.data import Dataset, build_dataset
from stewart.metrics import EvalSpec, accuracy_table, flat_metrics, group_mse
from stewart.model import ForwardKinematicsModel, load_model
from stewart.paper import TABLE_7_9
from stewart.settings import EvaluateSpec, RunSpec
from stewart.tracking import stored_config


@dataclass(frozen=True, eq=False)
class Evaluation:
    """A model's predictions on a set of trajectories and their accuracy."""

    truth: np.ndarray  # (N, T, 18) SI
    prediction: np.ndarray  # (N, T, 18) SI
    table: pd.DataFrame  # per channel, table units
    mse: dict[str, float]  # per group, SI
    figure_trajectory: int
    model_kind: str  # the network that predicted: "LSTM" or "MLP"

    @property
    def metrics(self) -> dict[str, float]:
        """Flat MLflow metrics: test/rmse/<channel>, test/max_error/<channel>, test/mse/<group>, …"""
        return flat_metrics(self.table, self.mse)


def evaluate_arrays(
    model: ForwardKinematicsModel, inputs: np.ndarray, targets: np.ndarray, dt: float, spec: EvalSpec
) -> Evaluation:
    """Predict physical targets from physical inputs (N, T, 18) and score them."""
    prediction = model.predict_physical(inputs)
    table = accuracy_table(targets, prediction, dt, spec)
    figure = min(max(spec.figure_trajectory, 0), len(targets) - 1)
    return Evaluation(targets, prediction, table, group_mse(targets, prediction), figure, model.spec.name.upper())


def evaluate_split(model: ForwardKinematicsModel, dataset: Dataset, split: str, spec: EvalSpec) -> Evaluation:
    """:func:`evaluate_arrays` on one split of a dataset."""
    inputs, targets = dataset.fetch(dataset.splits[split])
    return evaluate_arrays(model, inputs, targets, dataset.spec.dt, spec)


def comparison_table(table: pd.DataFrame) -> pd.DataFrame:
    """Tables 7-9: our RMSE, Max Error (after the warm-up), phase delay and grade beside the paper's."""
    rows = {}
    for name, (paper_rmse, paper_max) in TABLE_7_9.items():
        ours = table.loc[name]
        rows[name] = {
            "unit": ours["unit"],
            "rmse": ours["rmse"],
            "paper_rmse": paper_rmse,
            "paper/ours": paper_rmse / ours["rmse"],
            "max_error": ours["max_error"],
            "paper_max_error": paper_max,
            "phase_delay_s": ours["phase_delay_s"],
            "grade": ours["grade"],
        }
    return pd.DataFrame.from_dict(rows, orient="index")


def load_export(path: str | Path) -> tuple[np.ndarray, np.ndarray, float]:
    """Inputs, targets (N, T, 18) and Δt from an export file of ``stewart-data``; checks its channels."""
    path = Path(path)
    if not path.is_file():
        raise FileNotFoundError(f"no dataset file {path}")
    with np.load(path, allow_pickle=False) as archive:
        missing = {"inputs", "targets", "t", "input_names", "target_names"} - set(archive.files)
        if missing:
            raise ValueError(f"{path} lacks {sorted(missing)}: not an export of stewart-data")
        if tuple(archive["input_names"]) != INPUT_NAMES or tuple(archive["target_names"]) != TARGET_NAMES:
            raise ValueError(
                f"{path} has channels {tuple(archive['input_names'])} -> {tuple(archive['target_names'])}, "
                f"expected {INPUT_NAMES} -> {TARGET_NAMES}"
            )
        inputs, targets, t = archive["inputs"], archive["targets"], archive["t"]
    if inputs.ndim != 3 or inputs.shape != targets.shape or inputs.shape[1] != len(t) or len(t) < 2:
        raise ValueError(f"{path}: inputs {inputs.shape}, targets {targets.shape} and t {t.shape} do not fit")
    return inputs, targets, float(t[1] - t[0])


@hydra.main(config_path=str(CONF_DIR), config_name="evaluate", version_base="1.3")
def main(cfg: DictConfig) -> None:
    """Print (and with out=DIR write as CSV) Tables 7-9 of a run or checkpoint."""
    spec = EvaluateSpec.from_config(cfg)
    model = load_model(spec.run, spec.logger)
    if spec.dataset is None:  # the test split of the run's own data
        stored = RunSpec.from_config(stored_config(spec.logger, spec.run))
        dataset = build_dataset(stored.platform, stored.trajectory, stored.data, stored.seed)
        evaluation = evaluate_split(model, dataset, "test", spec.eval)
    else:
        inputs, targets, dt = load_export(spec.dataset)
        evaluation = evaluate_arrays(model, inputs, targets, dt, spec.eval)
    comparison = comparison_table(evaluation.table)
    print(comparison.to_string())
    if spec.out is not None:
        out = Path(spec.out)
        out.mkdir(parents=True, exist_ok=True)
        comparison.to_csv(out / "tables_7_9.csv")
        evaluation.table.to_csv(out / "accuracy.csv")
        print(f"wrote {out / 'tables_7_9.csv'} and {out / 'accuracy.csv'}")


if __name__ == "__main__":
    main()
