"""Each study's comparison table, the one its report builds, for the study's parent run to hold (``stewart-sweep``
hands :func:`study_table` to :func:`stewart.study.sweep.run_sweep`; :mod:`stewart.study.parent` logs it): Table 3
for ablation_arch, Table 4 for ablation_loss, goal G2 at steady state for the rate estimator's studies, its ratios
seed by seed for the seeds study, and one row a trial for any other."""

from __future__ import annotations

from collections.abc import Callable

import pandas as pd

from stewart.reporting.ablations import table_3, table_4
from stewart.reporting.rate_gate_goals import g2_table, study_scores
from stewart.reporting.rate_gate_seeds import seed_spread
from stewart.tracking.queries import study_runs


def steady_g2(runs: pd.DataFrame) -> pd.DataFrame:
    """The rate estimator's goal G2 at steady state, from its runs' suite scores (rate_gate.md's table)."""
    return g2_table(study_scores(runs), "steady")


TABLES: dict[str, Callable[[pd.DataFrame], pd.DataFrame]] = {
    "ablation_arch": table_3,
    "ablation_loss": table_4,
    "rate_gate": steady_g2,
    "rate_gate_gru": steady_g2,
    "rate_gate_gru_fixed": steady_g2,
    "rate_gate_seeds": seed_spread,
}


def study_table(study: str, metric: str) -> pd.DataFrame:
    """The comparison table of `study`'s finished runs in the current store; LookupError while it has none."""
    runs = study_runs(study)
    if runs.empty:
        raise LookupError(f"study {study} has no finished runs yet")
    return TABLES.get(study, lambda found: trial_table(found, metric))(runs)


def trial_table(runs: pd.DataFrame, metric: str) -> pd.DataFrame:
    """One row a finished trial: its number and run name, the params that differ across the trials, `metric`."""
    params = [c for c in runs.columns if c.startswith("params.") and runs[c].nunique(dropna=False) > 1]
    table = runs[["tags.trial", "tags.mlflow.runName", *params]].copy()
    table.columns = ["trial", "run", *(c.removeprefix("params.") for c in params)]
    table[metric] = runs.get(f"metrics.{metric}")
    table["trial"] = table["trial"].astype(int)
    return table.sort_values("trial").reset_index(drop=True)
