"""What every report shares: checking runs for the columns a table needs, formatting cells, the provenance
header, and copying a run's figures."""

from __future__ import annotations

import functools
import json
import math
import shutil
import tempfile
from collections.abc import Sequence
from pathlib import Path

import mlflow
import pandas as pd
from hydra.errors import HydraException

from stewart.config.compose import compose
from stewart.config.schemas import RunSpec
from stewart.core.provenance import report_header
from stewart.solvers.latency import step_latencies
from stewart.solvers.learned import LearnedFK
from stewart.study.spec import SweepSpec
from stewart.tracking.queries import study_parents
from stewart.tracking.spec import LoggerSpec
from stewart.training.record import run_params, stored_run_config

MSE_COLUMNS = {
    "pose": "metrics.test/mse/pose",
    "velocity": "metrics.test/mse/velocity",
    "acceleration": "metrics.test/mse/acceleration",
}


FIGURES = ("loss_curve.png", "pose.png", "velocity_acceleration.png")


REPORT_PACKAGES = ("torch", "lightning", "mlflow", "optuna")


GOAL_FACTOR = 3.0  # experiment=best's goal: every RMSE row at least 3x better than the paper's


def require(runs: pd.DataFrame, columns: Sequence[str], table: str) -> None:
    """ValueError naming the runs and the params or metrics they lack for `table` (an older layout, say)."""
    for column in columns:
        lacking = runs["run_id"][runs[column].isna()] if column in runs else runs["run_id"]
        if len(lacking):
            raise ValueError(
                f"{table} needs {column.split('.', 1)[-1]!r}, which run(s) {', '.join(map(str, lacking))} lack:"
                " logged by an older version of stewart? Rerun them, or leave them out with --study/--reference."
            )


def mean_sd(values: pd.Series) -> str:
    """'mean ± sd' over seeds (sample sd), or the value alone for one seed."""
    values = values.dropna().astype(float)
    if values.empty:
        return "—"
    if len(values) == 1:
        return f"{values.iloc[0]:.3g}"
    return f"{values.mean():.3g} ± {values.std(ddof=1):.2g}"


def number_cell(value: float) -> str:
    return "—" if math.isnan(value) else f"{value:.3g}"


def copy_figures(run_id: str, folder: Path, prefix: str) -> list[str]:
    """Copy the run's three figures into `folder` as <prefix>_<name>; their Markdown image lines."""
    lines = []
    with tempfile.TemporaryDirectory() as download:
        for name in FIGURES:
            local = mlflow.artifacts.download_artifacts(run_id=run_id, artifact_path=name, dst_path=download)
            shutil.copyfile(local, folder / f"{prefix}_{name}")
            lines.append(f"![{name}]({prefix}_{name})")
    return lines


def write_markdown(path: Path, title: str, sections: Sequence[str], runs: pd.DataFrame, **provenance: str) -> None:
    """The report at `path`: the provenance header (date, machine, commit, then `provenance` and what the `runs`
    it reads were built from, :func:`built_from`) and the sections."""
    header = report_header(title, packages=REPORT_PACKAGES, **provenance, **built_from(runs))
    path.write_text(header + "\n" + "\n".join(sections))


def built_from(runs: pd.DataFrame) -> dict[str, str]:
    """Provenance lines for the runs a report reads: their presets, the config values that every run sets
    away from its preset's (the overrides they share), and the keys whose overrides differ across runs.
    Where the store is kept (``logger.*``) is left out: it is not how a run was made. Last, the runs themselves,
    by name (:func:`run_list`)."""
    if runs.empty:
        return {"presets": "none", "MLflow_runs": "none"}
    presets = [str(p) for p in runs["tags.experiment_preset"]]
    overrides = []
    for preset, (_, run) in zip(presets, runs.iterrows(), strict=True):
        base = preset_params(preset)
        own = {k.removeprefix("params."): v for k, v in run.items() if k.startswith("params.") and isinstance(v, str)}
        overrides.append({k: v for k, v in own.items() if base.get(k) != v and not k.startswith("logger.")})
    first, keys = overrides[0], set().union(*overrides)
    shared = sorted(k for k in keys if all(o.get(k, None) == first.get(k) for o in overrides))
    return {
        "presets": ", ".join(sorted(set(presets))),
        "overrides_every_run_shares": " ".join(f"{k}={first[k]}" for k in shared) or "none",
        "overrides_that_differ_across_runs": ", ".join(sorted(keys - set(shared))) or "none",
        "MLflow_runs": run_list(runs),
    }


def run_list(runs: pd.DataFrame) -> str:
    """Each of `runs` once, as the name the MLflow UI shows it by and its id, in name order: ``name (id); …``
    (a trial's name holds commas)."""
    names = runs["tags.mlflow.runName"] if "tags.mlflow.runName" in runs else pd.Series("", index=runs.index)
    pairs = sorted(dict.fromkeys(zip(names.fillna("").astype(str), runs["run_id"].astype(str), strict=True)))
    return "; ".join(f"{name} ({run_id})" if name else run_id for name, run_id in pairs)


@functools.cache
def preset_params(preset: str) -> dict[str, str]:
    """The MLflow params a run of ``experiment=<preset>`` gets with no override; empty for a preset conf/ lacks."""
    try:
        return run_params(compose([f"experiment={preset}"]))
    except HydraException:
        return {}


def _param(value: str) -> str:
    """A logged param as a table shows it: a fraction to 3 significant figures, anything else as logged."""
    try:
        number = float(value)
    except (TypeError, ValueError):
        return value
    return value if number.is_integer() else f"{number:.3g}"


def minutes(run: pd.Series) -> float:
    """A run's wall time in minutes, start to end: data, training and evaluation."""
    return (run.end_time - run.start_time).total_seconds() / 60


def cost_table(runs: dict[str, pd.Series], logger: LoggerSpec) -> pd.DataFrame:
    """One row a labelled run: minutes, epochs, parameters and its compiled step's latency, the latencies measured
    side by side now (:func:`stewart.solvers.latency.step_latencies`, on the first run's process)."""
    models = {label: LearnedFK.load(str(run.run_id), logger) for label, run in runs.items()}
    first = str(next(iter(runs.values())).run_id)
    latency = step_latencies(models, RunSpec.from_config(stored_run_config(logger, first)))
    rows = []
    for label, run in runs.items():
        median, p99 = latency[label]
        rows.append(
            {
                "model": label,
                "run": str(run.run_id)[:8],
                "minutes": f"{minutes(run):.1f}",
                "epochs": int(float(run.get("metrics.test/epochs", math.nan))),
                "parameters": sum(p.numel() for p in models[label].model.network.parameters()),
                "median step (µs)": f"{median:.1f}",
                "p99 step (µs)": f"{p99:.1f}",
            }
        )
    return pd.DataFrame(rows)


def grid_progress(study: str, runs: pd.DataFrame) -> str:
    """How many of a grid study's points (seeds included) have finished `runs`, from the sweep its parent run
    logged; and what to run if not all."""
    parents = study_parents(study)
    if parents.empty:
        return f"{len(runs)} finished runs."
    spec = SweepSpec(**json.loads(mlflow.artifacts.load_text(f"runs:/{parents.run_id.iloc[0]}/sweep.json")))
    points = len(spec.grid())
    done = f"{len(runs)} of its {points} grid points have finished runs in this store"
    return f"{done}." if len(runs) >= points else f"{done}: rerun `stewart-sweep sweeps/{study}.yaml` for the rest."


def formatted_cells(frame: pd.DataFrame, digits: str = ".3g") -> pd.DataFrame:
    return frame.map(lambda v: "—" if pd.isna(v) else format(v, digits)).reset_index()
