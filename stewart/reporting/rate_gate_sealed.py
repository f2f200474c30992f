"""``rate_gate.md``'s sealed section: each run of the rate estimator's study and of its seeds study scored, when
the report is written, on the sealed suite (conf/suite/sealed.yaml): motion of kinds that no training family,
design suite, preset or sweep has, and that nothing but this scoring reads (docs/evaluation.md, "Where
learning pays")."""

from __future__ import annotations

from pathlib import Path

import mlflow
import pandas as pd

from stewart.config.schemas import RunSpec
from stewart.core.rate_gate import RateGate
from stewart.core.tables import markdown
from stewart.reporting.rate_gate_goals import NEVER_WORSE
from stewart.solvers.learned_filter import FILTER_ARTIFACT
from stewart.solvers.rate_scores import score_suite
from stewart.tracking.spec import LoggerSpec
from stewart.tracking.store import stored_config

SEALED = "sealed"
SEALED_GROUPS = ("velocity", "acceleration")


def sealed_scores(runs: pd.DataFrame) -> pd.DataFrame:
    """Every run's estimator on the sealed suite through its encoder of the run's resolution, as its run's
    ``eval.suite_trajectories`` says (:func:`stewart.solvers.rate_scores.score_suite`), with its resolution,
    seed and run id."""
    logger = LoggerSpec(tracking_uri=mlflow.get_tracking_uri(), artifact_location=None, experiment_name="")
    frames = []
    for _, run in runs.iterrows():
        spec = RunSpec.from_config(stored_config(logger, run.run_id))
        artifact = mlflow.artifacts.download_artifacts(run_id=run.run_id, artifact_path=FILTER_ARTIFACT)
        table = score_suite(spec, RateGate.read(Path(artifact)), suites=(SEALED,))[1]
        frames.append(
            table.assign(
                resolution_um=float(run["params.sensor.resolution_um"]),
                seed=int(run["params.seed"]),
                run_id=run.run_id,
            )
        )
    return pd.concat(frames, ignore_index=True)


def worst_seeds(scores: pd.DataFrame) -> pd.DataFrame:
    """Per scoring, resolution, group and family of `scores` (:func:`sealed_scores`, the velocity and
    acceleration rows): the worst seed's bar / estimator, the seeds, and the goal's verdict at that worst seed."""
    part = scores[scores["group"].isin(SEALED_GROUPS)]
    keys = ["scoring", "resolution_um", "group", "family"]
    table = part.groupby(keys, sort=True).agg(
        worst=("bar / estimator", "min"), seeds=("seed", "nunique"), bar=("bar filter", "first")
    )
    table["goal"] = [NEVER_WORSE[scoring] for scoring in table.index.get_level_values("scoring")]
    table["met"] = table["worst"] >= table["goal"]
    return table.reset_index()


def sealed_section(runs: pd.DataFrame) -> str:
    """The sealed suite's table at steady state and from 0.5 s, the worst seed in each cell, and the verdicts."""
    if runs.empty:
        return "## The sealed suite\n\nNo finished runs to score on it in this store.\n"
    table = worst_seeds(sealed_scores(runs))
    lines = []
    for scoring in NEVER_WORSE:  # steady state first, the headline
        rows = table[table["scoring"] == scoring]
        shown = rows.pivot(index=["resolution_um", "group"], columns="family", values="worst")
        verdict = "met" if rows["met"].all() else f"NOT met in {int((~rows['met']).sum())} of {len(rows)} cells"
        lines.append(
            f"### {scoring}\n\n{markdown(shown.map(lambda v: f'{v:.2f}').reset_index())}\n"
            f"Never worse (≥ {NEVER_WORSE[scoring]:g}x the bar in velocity and acceleration on every family,"
            f" at the worst of {int(rows['seeds'].max())} seed(s)): {verdict}.\n"
        )
    return (
        "## The sealed suite (conf/suite/sealed.yaml)\n\nMotion of four kinds that no training family, design"
        " suite, preset or sweep has, scored only here, when this report was written: the worst seed's bar /"
        " estimator in each cell.\n\n" + "\n".join(lines)
    )
