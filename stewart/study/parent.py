"""A study's parent run holds the study, so that opening it in the MLflow UI says what the study found: its
space and fixed overrides as params (:func:`space_params`), and, updated as each trial ends (:func:`record`),
the best value and the trials' counts as metrics, the best trial and its run as tags, and as artifacts under
``study/`` the trials (``trials.csv``), the study's comparison table (the reports' own, ``table.md`` and
``table.csv``, where the caller gives one) and Optuna's optimisation history, parameter importances and slice
plots (``optuna.visualization.matplotlib``)."""

from __future__ import annotations

import json
import logging
import tempfile
import time
from collections import Counter
from collections.abc import Callable
from pathlib import Path

import mlflow
import numpy as np
import optuna
import pandas as pd
from mlflow.entities import Metric
from optuna.trial import TrialState
from optuna.visualization import matplotlib as plots

from stewart.core.plots import save_figure
from stewart.core.tables import markdown
from stewart.study.spec import TRIAL_RUN_ATTR, SweepSpec

log = logging.getLogger(__name__)

StudyTable = Callable[[str, str], pd.DataFrame]  # (a study's name, its metric) -> its runs' comparison table

FIGURES = {
    "optimization_history.png": plots.plot_optimization_history,
    "param_importances.png": plots.plot_param_importances,
    "slice.png": plots.plot_slice,
}
COUNTED = {
    "complete": TrialState.COMPLETE,
    "failed": TrialState.FAIL,
    "running": TrialState.RUNNING,
    "pruned": TrialState.PRUNED,
}


def space_params(spec: SweepSpec) -> dict[str, str]:
    """The parent run's params: each searched key's values or range, the seeds, the fixed overrides, the metric
    and its direction, the sampler."""
    params = {f"space.{key}": json.dumps(values) for key, values in spec.space.items()}
    return params | {
        "seeds": json.dumps(list(spec.seeds)),
        "overrides": " ".join(spec.overrides) or "none",
        "metric": spec.metric,
        "direction": spec.direction,
        "sampler": spec.sampler,
    }


def summary(study: optuna.Study) -> pd.DataFrame:
    """One row a trial: number, state, value, params, MLflow run id."""
    rows = [
        {
            "trial": t.number,
            "state": t.state.name,
            "value": t.value,
            **t.params,
            "mlflow_run": t.user_attrs.get(TRIAL_RUN_ATTR),
        }
        for t in study.get_trials(deepcopy=False)
    ]
    return pd.DataFrame(rows).set_index("trial") if rows else pd.DataFrame()


def record(study: optuna.Study, client: mlflow.MlflowClient, parent: str, table: StudyTable | None = None) -> None:
    """Bring the parent run `parent` up to date with `study`: metrics, tags and artifacts (module docstring).
    A figure Optuna cannot draw yet (too few trials) is left out, and so is a table that cannot be built."""
    trials = study.get_trials(deepcopy=False)
    counts = Counter(t.state for t in trials)
    finished = counts[TrialState.COMPLETE] + counts[TrialState.FAIL] + counts[TrialState.PRUNED]
    now = int(time.time() * 1000)
    values = {f"study/trials_{name}": float(counts[state]) for name, state in COUNTED.items()}
    if counts[TrialState.COMPLETE]:
        best = study.best_trial
        values["study/best_value"] = float(best.value)
        client.set_tag(parent, "best_trial", str(best.number))
        client.set_tag(parent, "best_run_id", str(best.user_attrs.get(TRIAL_RUN_ATTR, "")))
    client.log_batch(parent, metrics=[Metric(k, v, now, finished) for k, v in values.items()])
    with tempfile.TemporaryDirectory() as tmp:
        folder = Path(tmp)
        summary(study).to_csv(folder / "trials.csv")
        if table is not None and counts[TrialState.COMPLETE]:
            mlflow.set_tracking_uri(client.tracking_uri)  # the table reads the study's runs where the parent is
            _write_table(table, study, folder)
        if counts[TrialState.COMPLETE] >= 2:
            _draw(study, folder)
        client.log_artifacts(parent, str(folder), "study")


def _write_table(table: StudyTable, study: optuna.Study, folder: Path) -> None:
    try:
        frame = table(study.study_name, (study.metric_names or ["value"])[0])
    except (LookupError, ValueError, KeyError) as error:  # runs that do not yet make the table
        log.info("[%s] no comparison table yet: %s", study.study_name, error)
        return
    frame.to_csv(folder / "table.csv", index=False)
    (folder / "table.md").write_text(markdown(frame))


def _draw(study: optuna.Study, folder: Path) -> None:
    for name, plot in FIGURES.items():
        try:
            axes = plot(study)
        except (ValueError, RuntimeError, ZeroDivisionError) as error:  # e.g. importances of a single value
            log.info("[%s] no %s yet: %s", study.study_name, name, error)
            continue
        first = np.ravel(axes)[0]
        save_figure(first.figure, folder / name)


def update_parent(study: optuna.Study, client: mlflow.MlflowClient, parent: str, table: StudyTable | None) -> None:
    """:func:`stewart.study.parent.record`, a failure of it logged as a warning."""
    try:
        record(study, client, parent, table)
    except Exception as error:  # the parent's view of the study must never stop the study
        log.warning(
            "[%s] the parent run %s was not updated: %s: %s", study.study_name, parent, type(error).__name__, error
        )
