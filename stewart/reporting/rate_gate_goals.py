"""Goal G2 of ``rate_gate.md``: its bar per family and rate group, and the suite tables of a rate
estimator study's runs that it is read from (docs/evaluation.md, "Where learning pays")."""

from __future__ import annotations

import mlflow
import numpy as np
import pandas as pd

STUDY = "rate_gate"  # the estimator's study, one run a resolution (sweeps/rate_gate.yaml)
# G2 against the strongest bar, at steady state on the generalization suite: the estimator's RMSE at least this
# many times better per family. The accelerations (linear and angular) alike, and the rates alike.
G2_ACCELERATION = {"sine": 6.0, "multisine": 3.0, "chirp": 2.0, "smooth_random": 2.0, "point_to_point": 1.25}
G2_RATE = {"sine": 3.0, "multisine": 1.5}  # 1 on every other family
COARSE_UM = 100.0  # the resolution where sine's goals are lower, COARSE_SINE's
COARSE_SINE = {"acceleration": 4.0, "rate": 2.0}
ACCELERATIONS = ("acceleration", "attitude_acceleration")
# Never worse than the bar on motion the estimator never saw (design and sealed suites): at steady state, and
# from 0.5 s, its warm-up included; on the design suite's sine-like families the margin must stay.
NEVER_WORSE = {"steady": 1.0, "from_0.5s": 0.8}
DESIGN_ACCELERATION = {"sine_slow": 3.0, "sine_between": 3.0, "multisine_fast": 2.0}


def goal(family: str, group: str, resolution_um: float) -> float:
    """G2's goal for one generalization family and rate group at `resolution_um`."""
    kind = "acceleration" if group in ACCELERATIONS else "rate"
    if family == "sine" and np.isclose(resolution_um, COARSE_UM):
        return COARSE_SINE[kind]
    return (G2_ACCELERATION if kind == "acceleration" else G2_RATE).get(family, 1.0)


def goals(rows: pd.DataFrame) -> np.ndarray:
    """G2's goal for each of `rows` (its family, group and resolution)."""
    cells = zip(rows["family"], rows["group"], rows["resolution_um"], strict=True)
    return np.array([goal(family, group, resolution) for family, group, resolution in cells])


def never_worse_goal(family: str, group: str, scoring: str) -> float:
    """The goal on a family of the design or sealed suite: NEVER_WORSE at `scoring`, more on the design suite's
    sine-like families' steady-state accelerations."""
    if scoring == "steady" and group in ACCELERATIONS:
        return DESIGN_ACCELERATION.get(family, NEVER_WORSE[scoring])
    return NEVER_WORSE[scoring]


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
    """Per resolution and rate group on the generalization suite: bar / estimator per family, with its goal and
    the oracle's ratio, and whether every family meets it."""
    part = generalization(scores, scoring)
    rows = []
    for (resolution, group), cell in part.groupby(["resolution_um", "group"], sort=True):
        row: dict[str, object] = {"resolution_um": resolution, "quantity": group}
        met = True
        for _, entry in cell.iterrows():
            bar = goal(entry["family"], group, resolution)
            met &= entry["bar / estimator"] >= bar
            oracle = "" if np.isnan(entry["bar / oracle"]) else f"; oracle {entry['bar / oracle']:.2f}"
            row[entry["family"]] = f"{entry['bar / estimator']:.2f} (≥ {bar:g}{oracle})"
        row["G2"] = "met" if met else "NOT met"
        rows.append(row)
    return pd.DataFrame(rows)
