"""Goal G2 of ``rate_gate.md``: its bar per family and rate group, and the suite tables of a rate
estimator study's runs that it is read from (docs/evaluation.md, "Where learning pays")."""

from __future__ import annotations

import mlflow
import numpy as np
import pandas as pd

STUDY = "rate_gate"  # the estimator's study, one run a resolution (sweeps/rate_gate.yaml)
HOME = ("sine", "multisine")  # G2's families with the higher bar
# G2, raised from its first bar once the estimator passed it: SG tuned per family over the estimator, at least
# (sine and multisine, every other family), per rate group; the attitude's alike; point_to_point's acceleration
# 1.5 beyond the linear ceiling.
G2_GOALS = {
    "velocity": (2.0, 1.0),
    "acceleration": (5.0, 2.0),
    "attitude_rate": (2.0, 1.0),
    "attitude_acceleration": (5.0, 2.0),
}
P2P_ACCELERATION = 1.5


def goal(family: str, group: str) -> float:
    """G2's bar for one family and rate group."""
    if family == "point_to_point" and group in ("acceleration", "attitude_acceleration"):
        return P2P_ACCELERATION
    home, other = G2_GOALS[group]
    return home if family in HOME else other


def goals(rows: pd.DataFrame) -> np.ndarray:
    """G2's bar for each of `rows` (its family and group)."""
    return np.array([goal(family, group) for family, group in zip(rows["family"], rows["group"], strict=True)])


def study_scores(runs: pd.DataFrame) -> pd.DataFrame:
    """Every run's suite table (its ``suite_scores.csv``), with its resolution and run id."""
    frames = []
    for _, run in runs.iterrows():
        table = pd.read_csv(mlflow.artifacts.download_artifacts(run_id=run.run_id, artifact_path="suite_scores.csv"))
        frames.append(table.assign(resolution_um=float(run["params.sensor.resolution_um"]), run_id=run.run_id))
    return pd.concat(frames, ignore_index=True)


def generalization(scores: pd.DataFrame, scoring: str) -> pd.DataFrame:
    """The generalization suite's rows of `scores` at `scoring` (steady, from_0.5s)."""
    return scores[(scores["suite"] == "generalization") & (scores["scoring"] == scoring)]


def g2_table(scores: pd.DataFrame, scoring: str) -> pd.DataFrame:
    """Per resolution and rate group on the generalization suite: SG / estimator per family, with its goal and
    the oracle's ratio, and whether every family meets it."""
    part = generalization(scores, scoring)
    rows = []
    for (resolution, group), cell in part.groupby(["resolution_um", "group"], sort=True):
        row: dict[str, object] = {"resolution_um": resolution, "quantity": group}
        met = True
        for _, entry in cell.iterrows():
            bar = goal(entry["family"], group)
            met &= entry["savgol / estimator"] >= bar
            oracle = "" if np.isnan(entry["savgol / oracle"]) else f"; oracle {entry['savgol / oracle']:.2f}"
            row[entry["family"]] = f"{entry['savgol / estimator']:.2f} (≥ {bar:g}{oracle})"
        row["G2"] = "met" if met else "NOT met"
        rows.append(row)
    return pd.DataFrame(rows)
