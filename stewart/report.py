"""``stewart-report``: the paper's Tables 3, 4 and 7-9 and figures, rebuilt from MLflow runs, beside the paper's.

    stewart-report [--study ablation_arch --study ablation_loss] [--out reports/] [--reference RUN_ID] [overrides …]
    stewart-report --best [RUN_ID] [--out reports/] [overrides …]
    stewart-report --generalization [--run RUN_ID …] [--out reports/] [overrides …]
    stewart-report --data-scale [--out reports/] [overrides …]

Reads the child runs of each study with ``mlflow.search_runs`` and writes
``ablations.md``, one CSV a table and the PNG figures. With ``--best`` it
writes ``best.md`` instead: the ``experiment=best`` and ``experiment=best_lstm``
runs against their goal (every RMSE row of Tables 7-9 at least 3x better than
the paper's), their cost, and the ``best_ablation`` and ``best_lstm_search``
studies beside them. With ``--data-scale`` it writes ``data_scale.md``: test
RMSE against trajectories from the ``data_scale`` studies, with slopes and cost. With ``--generalization`` it writes
``generalization.md``: the paper, best and mixture runs scored on every family
of the generalization suite (``stewart-evaluate suite=generalization``), beside
Newton-Raphson and the hybrid. The store is the composed config's
(``logger.*`` overrides, ``$MLFLOW_TRACKING_URI``) unless ``--tracking-uri``
names one. The same runs give the same bytes, apart from the date in the header
and the step latencies, which are measured when the report is written.
"""

from __future__ import annotations

import argparse
import functools
import json
import math
import shutil
import tempfile
from collections.abc import Callable, Iterator, Sequence
from contextlib import contextmanager
from dataclasses import replace
from pathlib import Path

import matplotlib

matplotlib.use("Agg")

import matplotlib.pyplot as plt
import mlflow
import numpy as np
import pandas as pd
from hydra.errors import HydraException
from omegaconf import OmegaConf

from stewart import registry
from stewart.benchmark import step_latencies
from stewart.channels import TARGET_NAMES
from stewart.evaluate import metric_name
from stewart.fk import LearnedFK
from stewart.metrics import grade, overall_grade
from stewart.model import load_model
from stewart.paper import TABLE_3, TABLE_4, TABLE_7_9
from stewart.provenance import report_header
from stewart.settings import RunSpec, compose
from stewart.suite import SuiteSpec, family_set
from stewart.sweep import SweepSpec
from stewart.tables import markdown
from stewart.tracking import LoggerSpec, stored_config
from stewart.train import run_params

STUDIES = ("ablation_arch", "ablation_loss")
WEIGHT_COLUMNS = ("params.loss.pose", "params.loss.velocity", "params.loss.acceleration")  # ω_p, ω_v, ω_a
MSE_COLUMNS = {
    "pose": "metrics.test/mse/pose",
    "velocity": "metrics.test/mse/velocity",
    "acceleration": "metrics.test/mse/acceleration",
}
FIGURES = ("loss_curve.png", "pose.png", "velocity_acceleration.png")
REPORT_PACKAGES = ("torch", "lightning", "mlflow", "optuna")
BEST_STUDY = "best_ablation"
BEST_LSTM_STUDY = "best_lstm_search"
# The LSTM choices the search varies, as the best report shows them (MLflow param names).
BEST_LSTM_CHOICES = (
    "model.initial_state",
    "model.num_layers",
    "model.hidden_size",
    "optim.lr",
    "data.burn_in",
    "loss.name",
)
GOAL_FACTOR = 3.0  # experiment=best's goal: every RMSE row at least 3x better than the paper's
# PNG metadata without the matplotlib version: the same runs give the same bytes
_PNG = {"metadata": {"Software": None}}


def study_runs(study: str) -> pd.DataFrame:
    """The finished child runs of `study` (one a trial), oldest first."""
    runs = mlflow.search_runs(
        search_all_experiments=True,
        filter_string=f"tags.study = '{study}' and attributes.status = 'FINISHED'",
        order_by=["attributes.start_time ASC"],
    )
    if runs.empty:
        return runs
    return runs[runs["tags.experiment_preset"] != "sweep"].reset_index(drop=True)  # not the parent run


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


def table_3(runs: pd.DataFrame) -> pd.DataFrame:
    """Layers × units: best validation loss, physical test MSEs and s/epoch over seeds, beside Table 3."""
    keys = ["params.model.num_layers", "params.model.hidden_size"]
    require(
        runs, [*keys, "metrics.val/best_loss", *MSE_COLUMNS.values(), "metrics.test/median_epoch_time_s"], "Table 3"
    )
    rows = []
    for (layers, units), cell in runs.groupby(keys, sort=False):
        paper_val, paper_time = TABLE_3.get((int(layers), int(units)), (math.nan, math.nan))
        rows.append(
            {
                "layers": int(layers),
                "units": int(units),
                "seeds": len(cell),
                "val loss (normalised)": mean_sd(cell["metrics.val/best_loss"]),
                "paper val MSE": _number(paper_val),
                **{f"test MSE {g}": mean_sd(cell[c]) for g, c in MSE_COLUMNS.items()},
                "s/epoch": mean_sd(cell["metrics.test/median_epoch_time_s"]),
                "paper s/epoch (GPU)": _number(paper_time),
            }
        )
    return pd.DataFrame(rows).sort_values(["layers", "units"]).reset_index(drop=True)


def table_4(runs: pd.DataFrame) -> pd.DataFrame:
    """Loss-weight schemes: the runs' weights, physical test MSE per group over seeds, beside Table 4."""
    require(runs, ["params.loss.name", *MSE_COLUMNS.values(), *WEIGHT_COLUMNS], "Table 4")
    rows = []
    for scheme, cell in runs.groupby("params.loss.name", sort=False):
        paper = TABLE_4.get(str(scheme), (math.nan, math.nan, math.nan))
        weights = " : ".join(f"{float(cell[column].iloc[0]):g}" for column in WEIGHT_COLUMNS)
        row = {"scheme": scheme, "weights": weights, "seeds": len(cell)}
        for (group, column), paper_value in zip(MSE_COLUMNS.items(), paper, strict=True):
            row[f"{group} MSE"] = mean_sd(cell[column])
            row[f"paper {group}"] = _number(paper_value)
        rows.append(row)
    return pd.DataFrame(rows).sort_values("scheme").reset_index(drop=True)


def tables_7_9(run: pd.Series) -> pd.DataFrame:
    """The reference run's RMSE, Max Error after the warm-up, phase delay and grade, beside Tables 7-9."""
    require(run.to_frame().T, [f"metrics.test/{m}/{c}" for m in ("rmse", "max_error") for c in TABLE_7_9], "Tables 7-9")
    rows = []
    for name, (paper_rmse, paper_max) in TABLE_7_9.items():
        rmse = float(run[f"metrics.test/rmse/{name}"])
        max_error = float(run[f"metrics.test/max_error/{name}"])
        delay = run.get(f"metrics.test/phase_delay_s/{name}", math.nan)
        rows.append(
            {
                "channel": name,
                "RMSE": f"{rmse:.4g}",
                "paper RMSE": f"{paper_rmse:g}",
                "Max Error": f"{max_error:.4g}",
                "paper Max Error": f"{paper_max:g}",
                "phase delay (s)": "—" if pd.isna(delay) else f"{float(delay):.3f}",
                "grade": overall_grade(grade(name, "rmse", rmse), grade(name, "max_error", max_error)),
            }
        )
    return pd.DataFrame(rows)


def _number(value: float) -> str:
    return "—" if math.isnan(value) else f"{value:.3g}"


def find_run(run_id: str) -> pd.Series:
    """One run by id, as a row of ``mlflow.search_runs``; LookupError naming it if the store has none."""
    found = mlflow.search_runs(search_all_experiments=True, filter_string=f"attributes.run_id = '{run_id}'")
    if found.empty:
        raise LookupError(f"no MLflow run {run_id!r} in {mlflow.get_tracking_uri()}")
    return found.iloc[0]


def reference_run(arch: pd.DataFrame, run_id: str | None) -> pd.Series | None:
    """The run named, else the 3 × 32, weights B, seed 0 run of the architecture study."""
    if run_id is not None:
        return find_run(run_id)
    if arch.empty:
        return None
    match = arch[
        (arch["params.model.num_layers"] == "3")
        & (arch["params.model.hidden_size"] == "32")
        & (arch["params.loss.name"] == "B")
        & (arch["params.seed"] == "0")
    ]
    return match.iloc[0] if not match.empty else None


def plot_validation_curves(runs: pd.DataFrame, path: Path) -> None:
    """Validation loss against epoch for every cell of the architecture grid, one line a seed."""
    client = mlflow.MlflowClient()
    fig, ax = plt.subplots(figsize=(8, 5))
    cells = sorted(
        runs.groupby(["params.model.num_layers", "params.model.hidden_size"]).groups.items(),
        key=lambda c: (int(c[0][0]), int(c[0][1])),
    )
    colours = plt.cm.viridis(np.linspace(0, 0.95, max(1, len(cells))))
    for colour, ((layers, units), index) in zip(colours, cells, strict=True):
        for k, run_id in enumerate(sorted(runs.loc[index, "run_id"])):
            history = sorted(client.get_metric_history(run_id, "val/loss"), key=lambda m: m.step)
            epoch_at = {m.step: m.value for m in client.get_metric_history(run_id, "epoch")}
            ax.plot(
                [epoch_at.get(m.step, math.nan) for m in history],
                [m.value for m in history],
                color=colour,
                alpha=0.8,
                label=f"{layers} × {units}" if k == 0 else None,
            )
    ax.set(
        xlabel="epoch",
        ylabel="validation loss (eq. 3-8, normalised)",
        yscale="log",
        title="Validation loss by architecture",
    )
    ax.legend(ncol=2, fontsize=8)
    ax.grid(True, which="both", alpha=0.3)
    fig.tight_layout()
    fig.savefig(path, dpi=110, **_PNG)
    plt.close(fig)


def plot_mse_vs_layers(runs: pd.DataFrame, path: Path) -> None:
    """Physical test MSE of each group against layers, one line per unit count, mean ± sd over seeds."""
    fig, axes = plt.subplots(1, 3, figsize=(13, 4))
    for ax, (group, column) in zip(axes, MSE_COLUMNS.items(), strict=True):
        for units, by_units in sorted(runs.groupby("params.model.hidden_size"), key=lambda g: int(g[0])):
            stats = (
                by_units.groupby(by_units["params.model.num_layers"].astype(int))[column]
                .agg(["mean", "std"])
                .sort_index()
            )
            ax.errorbar(
                stats.index, stats["mean"], yerr=stats["std"].fillna(0), marker="o", capsize=3, label=f"{units} units"
            )
        ax.set(xlabel="LSTM layers", ylabel=f"test MSE {group} (SI)", yscale="log", title=group)
        ax.grid(True, which="both", alpha=0.3)
        ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=110, **_PNG)
    plt.close(fig)


def copy_figures(run_id: str, folder: Path, prefix: str) -> list[str]:
    """Copy the run's three figures into `folder` as <prefix>_<name>; their Markdown image lines."""
    lines = []
    with tempfile.TemporaryDirectory() as download:
        for name in FIGURES:
            local = mlflow.artifacts.download_artifacts(run_id=run_id, artifact_path=name, dst_path=download)
            shutil.copyfile(local, folder / f"{prefix}_{name}")
            lines.append(f"![{name}]({prefix}_{name})")
    return lines


@contextmanager
def staged(out: Path) -> Iterator[Path]:
    """A scratch folder whose files are copied into `out` only if the block completes: a failure writes nothing."""
    with tempfile.TemporaryDirectory() as tmp:
        staging = Path(tmp)
        yield staging
        out.mkdir(parents=True, exist_ok=True)
        for item in staging.iterdir():
            shutil.copyfile(item, out / item.name)


def write_markdown(path: Path, title: str, sections: Sequence[str], runs: pd.DataFrame, **provenance: str) -> None:
    """The report at `path`: the provenance header (date, machine, commit, then `provenance` and what the `runs`
    it reads were built from, :func:`built_from`) and the sections."""
    header = report_header(title, packages=REPORT_PACKAGES, **provenance, **built_from(runs))
    path.write_text(header + "\n" + "\n".join(sections))


def built_from(runs: pd.DataFrame) -> dict[str, str]:
    """Provenance lines for the runs a report reads: their presets, the config values that every run sets
    away from its preset's (the overrides they share), and the keys whose overrides differ across runs.
    Where the store is kept (``logger.*``) is left out: it is not how a run was made."""
    if runs.empty:
        return {"presets": "none"}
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
    }


@functools.cache
def preset_params(preset: str) -> dict[str, str]:
    """The MLflow params a run of ``experiment=<preset>`` gets with no override; empty for a preset conf/ lacks."""
    try:
        return run_params(compose([f"experiment={preset}"]))
    except HydraException:
        return {}


def table_3_section(arch: pd.DataFrame, staging: Path) -> str:
    """Table 3 with its CSV and the two architecture figures, written into `staging`."""
    t3 = table_3(arch)
    t3.to_csv(staging / "table3.csv", index=False)
    plot_validation_curves(arch, staging / "validation_loss_by_cell.png")
    plot_mse_vs_layers(arch, staging / "mse_vs_layers.png")
    return (
        "## Table 3: layers × units\n\nValidation loss is eq. 3-8 in normalised space (the paper's column is"
        " most likely its pose MSE: docs/spec.md, Ablations); test MSEs are physical (m², (m/s)², (m/s²)²) over"
        " the 18 channels' groups; s/epoch is the median epoch on this CPU, validation included, against the"
        " paper's RTX 3060.\n\n"
        + markdown(t3)
        + "\n![validation loss](validation_loss_by_cell.png)\n\n![MSE vs layers](mse_vs_layers.png)\n"
    )


def table_4_section(loss: pd.DataFrame, staging: Path) -> str:
    """Table 4 with its CSV, written into `staging`."""
    t4 = table_4(loss)
    t4.to_csv(staging / "table4.csv", index=False)
    return "## Table 4: loss weights\n\nPhysical test MSE per group, mean ± sd over seeds.\n\n" + markdown(t4)


def tables_7_9_section(ref: pd.Series, staging: Path) -> str:
    """Tables 7-9 of the reference run with their CSV and the run's figures, written into `staging`."""
    t79 = tables_7_9(ref)
    t79.to_csv(staging / "tables_7_9.csv", index=False)
    figures = copy_figures(str(ref.run_id), staging, "reference")
    return (
        f"## Tables 7–9: reference run {ref.run_id}\n\n3 × 32, weights B, seed 0. RMSE over all steps;"
        " Max Error and phase delay after the warm-up (0.25 s pose, 0.5 s rates);"
        " positions in m, angles in degrees.\n\n" + markdown(t79) + "\n" + "\n\n".join(figures) + "\n"
    )


def build_report(studies: Sequence[str], out: Path, reference: str | None = None) -> Path:
    """Write ablations.md, the table CSVs and the figures for `studies` into `out`; returns the Markdown path."""
    runs = {study: study_runs(study) for study in studies}
    arch = runs.get("ablation_arch", pd.DataFrame())
    loss = runs.get("ablation_loss", pd.DataFrame())
    ref = reference_run(arch, reference)
    with staged(out) as staging:
        sections = [
            *([table_3_section(arch, staging)] if not arch.empty else []),
            *([table_4_section(loss, staging)] if not loss.empty else []),
            *([tables_7_9_section(ref, staging)] if ref is not None else []),
        ]
        run_ids = [str(ref.run_id)] if ref is not None else []
        for frame in runs.values():
            run_ids.extend(sorted(frame["run_id"]) if not frame.empty else [])
        write_markdown(
            staging / "ablations.md",
            "Ablations of Li & Li (2026), rebuilt from MLflow",
            sections
            or ["No finished runs of these studies in this store: run `stewart-sweep sweeps/<study>.yaml` first.\n"],
            pd.concat([*runs.values(), *([ref.to_frame().T] if ref is not None else [])]).drop_duplicates("run_id"),
            studies=", ".join(f"{s} ({len(runs[s])} runs)" for s in studies),
            tracking_uri=mlflow.get_tracking_uri(),
            MLflow_run_ids=", ".join(dict.fromkeys(run_ids)) or "none",
        )
    return out / "ablations.md"


def latest_preset_run(preset: str) -> pd.Series | None:
    """The latest finished ``experiment=<preset>`` run that no sweep started, or None."""
    runs = mlflow.search_runs(
        search_all_experiments=True,
        filter_string=f"tags.experiment_preset = '{preset}' and attributes.status = 'FINISHED'",
        order_by=["attributes.start_time DESC"],
    )
    if "tags.study" in runs:
        runs = runs[runs["tags.study"].isna()]
    return None if runs.empty else runs.iloc[0]


def latest_best_run() -> pd.Series:
    """The latest finished ``experiment=best`` run that no sweep started; LookupError if there is none."""
    run = latest_preset_run("best")
    if run is None:
        raise LookupError(
            f"no finished experiment=best run in {mlflow.get_tracking_uri()}: run `stewart-train experiment=best`"
        )
    return run


def goal_table(run: pd.Series) -> pd.DataFrame:
    """Each RMSE row of Tables 7-9 against the paper's: the ratio, the goal (paper / 3) and whether it is met."""
    needed = [f"metrics.test/{m}/{c}" for m in ("rmse", "rmse_after_warmup") for c in TABLE_7_9]
    require(run.to_frame().T, needed, "the goal table")
    rows = []
    for name, (paper_rmse, _) in TABLE_7_9.items():
        rmse = float(run[f"metrics.test/rmse/{name}"])
        rows.append(
            {
                "channel": name,
                "RMSE": f"{rmse:.3g}",
                "RMSE after warm-up": f"{float(run[f'metrics.test/rmse_after_warmup/{name}']):.3g}",
                "paper RMSE": f"{paper_rmse:g}",
                "goal (≤)": f"{paper_rmse / GOAL_FACTOR:.3g}",
                "paper / ours": f"{paper_rmse / rmse:.1f}",
                "met": "yes" if paper_rmse / rmse >= GOAL_FACTOR else "NO",
            }
        )
    return pd.DataFrame(rows)


def ratio_table(runs: pd.DataFrame, choices: Sequence[str] = ("model.activation", "model.skip")) -> pd.DataFrame:
    """One row a run: its config `choices`, seed, epochs, wall time, and paper RMSE / ours for every row of
    Tables 7-9."""
    needed = [*(f"params.{key}" for key in choices), "params.seed", "metrics.test/epochs"]
    require(runs, [*needed, *(f"metrics.test/rmse/{c}" for c in TABLE_7_9)], "the ratio table")
    rows = []
    for _, run in runs.iterrows():
        ratios = {name: paper / float(run[f"metrics.test/rmse/{name}"]) for name, (paper, _) in TABLE_7_9.items()}
        rows.append(
            {
                "run": str(run.run_id)[:8],
                **{key.split(".", 1)[-1]: _param(run[f"params.{key}"]) for key in choices},
                "seed": run["params.seed"],
                "epochs": int(float(run["metrics.test/epochs"])),
                "minutes": f"{minutes(run):.1f}",
                **{name: f"{ratio:.1f}" for name, ratio in ratios.items()},
                "worst": f"{min(ratios.values()):.1f}",
            }
        )
    return pd.DataFrame(rows)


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
    side by side now (:func:`stewart.benchmark.step_latencies`, on the first run's process)."""
    models = {label: LearnedFK.load(str(run.run_id), logger) for label, run in runs.items()}
    first = str(next(iter(runs.values())).run_id)
    latency = step_latencies(models, RunSpec.from_config(stored_config(logger, first)))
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


def build_best_report(out: Path, logger: LoggerSpec, run_id: str | None = None, lstm_run_id: str | None = None) -> Path:
    """Write best.md (with its CSVs and the runs' figures) into `out`: the best MLP and, when the store has one,
    the best LSTM against the goal, their cost, and the studies that chose them; returns the Markdown path."""
    run = find_run(run_id) if run_id is not None else latest_best_run()
    lstm = find_run(lstm_run_id) if lstm_run_id is not None else latest_preset_run("best_lstm")
    ablation, search = study_runs(BEST_STUDY), study_runs(BEST_LSTM_STUDY)
    with staged(out) as staging:
        sections = [best_run_section(run, staging)]
        if lstm is not None:
            sections.append(best_run_section(lstm, staging, BEST_LSTM_CHOICES))
            cost = cost_table({"best MLP": run, "best LSTM": lstm}, logger)
            sections.append(
                "## Cost\n\nWall minutes of each run on this machine (data, training and evaluation), and one"
                " compiled streaming step (`LearnedFK.stream()`), the two measured one after the other when this"
                " report was written.\n\n" + markdown(cost)
            )
        if not ablation.empty:
            sections.append(best_ablation_section(ablation, staging))
        if not search.empty:
            sections.append(best_lstm_search_section(search, staging))
        lstm_ids = [str(lstm.run_id)] if lstm is not None else []
        write_markdown(
            staging / "best.md",
            "experiment=best and experiment=best_lstm against Tables 7-9, from MLflow",
            sections,
            pd.concat([run.to_frame().T, *([lstm.to_frame().T] if lstm is not None else []), ablation, search]),
            tracking_uri=mlflow.get_tracking_uri(),
            MLflow_run_ids=", ".join(
                [str(run.run_id), *lstm_ids, *sorted(ablation.get("run_id", [])), *sorted(search.get("run_id", []))]
            ),
        )
    crown(logger, str(run.run_id))
    return out / "best.md"


def crown(logger: LoggerSpec, run_id: str) -> None:
    """Register the best run's model under conf/register.yaml's name and alias; say so, or why not."""
    cfg = compose([f"run={run_id}"], config_name="register")
    try:
        version = registry.register(logger, run_id, cfg.name, cfg.alias)
    except LookupError as error:
        print(f"not registered: {error}")
        return
    print(f"registered run {run_id} as {registry.model_uri(cfg.name, cfg.alias, version)}")


def best_run_section(run: pd.Series, staging: Path, choices: Sequence[str] = ("model.activation", "model.skip")) -> str:
    """A preset run's RMSE rows against the goal, with its CSV and the run's figures, written into `staging`."""
    preset = str(run["tags.experiment_preset"])
    goals = goal_table(run)
    goals.to_csv(staging / f"{preset}_goal.csv", index=False)
    met = (goals["met"] == "yes").sum()
    missed = ", ".join(goals["channel"][goals["met"] != "yes"]) or "none"
    return (
        f"## experiment={preset}, run {run.run_id}\n\nTrained at commit {run.get('tags.git_commit', '?')}."
        f" {met} of {len(goals)} RMSE rows are at least {GOAL_FACTOR:g}x better than the paper's"
        f" (missed: {missed}). RMSE over all test steps (the column compared), and after"
        " the warm-up; positions in m, angles in degrees, rates in m/s and m/s².\n\n"
        + markdown(goals)
        + "\n"
        + markdown(ratio_table(run.to_frame().T, choices))
        + "\n"
        + "\n\n".join(copy_figures(str(run.run_id), staging, preset))
        + "\n"
    )


def best_lstm_search_section(search: pd.DataFrame, staging: Path) -> str:
    """The best_lstm_search study's finished trials as paper RMSE / ours, best validation pose first, with its CSV."""
    search = search.sort_values("metrics.val/mse/pose").reset_index(drop=True)
    table = ratio_table(search, BEST_LSTM_CHOICES)
    table.insert(1, "val pose MSE", [f"{v:.3g}" for v in search["metrics.val/mse/pose"]])
    table.to_csv(staging / "best_lstm_search.csv", index=False)
    return (
        f"## {BEST_LSTM_STUDY}: choosing the LSTM\n\n`stewart-sweep sweeps/{BEST_LSTM_STUDY}.yaml`: TPE at a short"
        " budget of optimiser steps, ranked by the physical validation pose MSE (the study's metric); pruned"
        " trials are left out. Each ratio cell is paper RMSE / ours on the test split.\n\n" + markdown(table)
    )


def best_ablation_section(ablation: pd.DataFrame, staging: Path) -> str:
    """The best_ablation study's runs as paper RMSE / ours, with its CSV, written into `staging`."""
    table = ratio_table(ablation)
    table.to_csv(staging / "best_ablation.csv", index=False)
    return (
        f"## {BEST_STUDY}: activation × linear skip\n\nThe preset's data, batches and schedule at the"
        " epochs shown (`stewart-sweep sweeps/best_ablation.yaml`); each cell is paper RMSE / ours, and"
        f" the goal is ≥ {GOAL_FACTOR:g} in every column. {grid_progress(BEST_STUDY, ablation)}\n\n" + markdown(table)
    )


def grid_progress(study: str, runs: pd.DataFrame) -> str:
    """How many of a grid study's points (seeds included) have finished `runs`, from the sweep its parent run
    logged; and what to run if not all."""
    parents = mlflow.search_runs(
        search_all_experiments=True,
        filter_string=f"tags.study = '{study}' and tags.experiment_preset = 'sweep'",
        order_by=["attributes.start_time DESC"],
    )
    if parents.empty:
        return f"{len(runs)} finished runs."
    spec = SweepSpec(**json.loads(mlflow.artifacts.load_text(f"runs:/{parents.run_id.iloc[0]}/sweep.json")))
    points = len(spec.grid())
    done = f"{len(runs)} of its {points} grid points have finished runs in this store"
    return f"{done}." if len(runs) >= points else f"{done}: rerun `stewart-sweep sweeps/{study}.yaml` for the rest."


# The data-scale studies (sweeps/data_scale*.yaml) and what sets each apart.
DATA_SCALE_STUDIES = {
    "data_scale": "exact leg lengths, rates and accelerations (the paper's setting)",
    "data_scale_encoder": "a 10 µm length encoder: the MLP on the encoder filter's rates, the LSTM on the lengths",
}


def scale_points(runs: pd.DataFrame) -> pd.DataFrame:
    """One row a run of a data-scale study: model family, preset, trajectories, seed, wall minutes and the
    pooled test RMSE of each quantity over all steps (Tables 7-9's protocol)."""
    needed = ["params.model.name", "params.data.n_trajectories", "params.seed"]
    require(runs, [*needed, *(f"metrics.test/rmse/{c}" for c in TABLE_7_9)], "the data-scale report")
    rows = []
    for _, run in runs.iterrows():
        rmse = {q: pooled_rmse(lambda c, r=run: float(r[f"metrics.test/rmse/{c}"]), q) for q in QUANTITIES}
        rows.append(
            {
                "model": str(run["params.model.name"]),
                "preset": str(run["tags.experiment_preset"]),
                "trajectories": int(run["params.data.n_trajectories"]),
                "seed": int(run["params.seed"]),
                "minutes": minutes(run),
                "run_id": str(run.run_id),
                **rmse,
            }
        )
    return pd.DataFrame(rows).sort_values(["model", "trajectories", "seed"]).reset_index(drop=True)


def scale_summary(points: pd.DataFrame) -> pd.DataFrame:
    """Mean and sd over seeds of each quantity's RMSE and of the minutes, per model and data size (long form)."""
    long = points.melt(
        id_vars=["model", "preset", "trajectories", "seed", "minutes"], value_vars=list(QUANTITIES), var_name="quantity"
    )
    grouped = long.groupby(["model", "preset", "trajectories", "quantity"], sort=False)
    return grouped.agg(
        mean=("value", "mean"), sd=("value", "std"), seeds=("seed", "count"), minutes=("minutes", "mean")
    ).reset_index()


def scale_slopes(summary: pd.DataFrame) -> pd.DataFrame:
    """The least-squares slope of log10 RMSE against log10 trajectories, per model and quantity: -0.5 is the
    1/√n of averaging noise, 0 no gain from data."""
    rows = []
    for model, part in summary.groupby("model", sort=False):
        row = {"model": model}
        for quantity in QUANTITIES:
            cell = part[part["quantity"] == quantity]
            row[quantity] = f"{np.polyfit(np.log10(cell['trajectories']), np.log10(cell['mean']), 1)[0]:.2f}"
        rows.append(row)
    return pd.DataFrame(rows)


def paper_rmse(quantity: str) -> float:
    """The paper's Tables 7-9 RMSE of a quantity, pooled over its channels, in table units."""
    return pooled_rmse(lambda c: TABLE_7_9[c][0], quantity)


def plot_data_scale(summary: pd.DataFrame, title: str, path: Path) -> None:
    """RMSE of each quantity against trajectories, log-log, mean ± sd over seeds per model, the paper's line."""
    fig, axes = plt.subplots(1, len(QUANTITIES), figsize=(16, 4.2))
    for ax, (quantity, (_, unit)) in zip(axes, QUANTITIES.items(), strict=True):
        for (model, preset), part in summary[summary["quantity"] == quantity].groupby(["model", "preset"], sort=False):
            label = f"{model} (experiment={preset})"
            ax.errorbar(
                part["trajectories"], part["mean"], yerr=part["sd"].fillna(0), marker="o", capsize=3, label=label
            )
        ax.axhline(paper_rmse(quantity), color="grey", linestyle="--", label="paper (100 trajectories)")
        ax.set(xscale="log", yscale="log", xlabel="trajectories", ylabel=f"test RMSE ({unit})", title=quantity)
        ax.grid(True, which="both", alpha=0.3)
    axes[0].legend(fontsize=8)
    fig.suptitle(title)
    fig.tight_layout()
    fig.savefig(path, dpi=100, **_PNG)
    plt.close(fig)


def lstm_against_mlp(summary: pd.DataFrame) -> pd.DataFrame:
    """Per data size both models have runs at: the LSTM's mean RMSE over the MLP's for each quantity (below 1:
    the LSTM is better)."""
    means = summary.pivot_table(index=["trajectories", "quantity"], columns="model", values="mean").dropna()
    ratio = (means["lstm"] / means["mlp"]).unstack("quantity")[list(QUANTITIES)]
    table = ratio.map(lambda v: f"{v:.2f}").reset_index()
    table["LSTM better in"] = [f"{int((row < 1).sum())} of {len(QUANTITIES)}" for _, row in ratio.iterrows()]
    return table


def data_scale_conclusion(summary: pd.DataFrame, longer: float, slower: float) -> str:
    """Plain words from the numbers: where the LSTM beats the MLP, and what it costs (`longer`: its minutes a run
    over the MLP's, `slower`: its step latency over the MLP's)."""
    means = summary.pivot_table(index=["trajectories", "quantity"], columns="model", values="mean").dropna()
    better = (means["lstm"] < means["mlp"]).unstack("quantity")[list(QUANTITIES)]
    everywhere = [int(n) for n, row in better.iterrows() if row.all()]
    wins = {q: [int(n) for n in better.index[better[q]]] for q in QUANTITIES}
    where = ", ".join(f"{q} at {', '.join(map(str, n))} trajectories" for q, n in wins.items() if n)
    verdict = (
        f"at {', '.join(map(str, everywhere))} trajectories the LSTM is better in every quantity: there memory"
        " is worth its cost."
        if everywhere
        else "at no data size measured is the LSTM better in every quantity: memory does not pay for itself here."
    )
    sizes = ", ".join(str(int(n)) for n in better.index)
    accurate = (
        f"The LSTM is more accurate than the MLP in {where}"
        if where
        else "The LSTM is less accurate than the MLP in every quantity at every size"
    )
    return (
        f"{accurate} (sizes both have runs at: {sizes}). It takes {longer:.1f}x the MLP's"
        f" minutes a run at this budget and {slower:.1f}x its step latency; {verdict}"
    )


def data_scale_section(study: str, runs: pd.DataFrame, logger: LoggerSpec, staging: Path) -> tuple[str, pd.DataFrame]:
    """One study's tables, figure, slopes, costs and conclusion, written into `staging`; and its summary."""
    points = scale_points(runs)
    if set(points["model"]) != {"lstm", "mlp"}:
        raise ValueError(f"study {study} has finished runs of {sorted(set(points['model']))} only: it compares both")
    summary = scale_summary(points)
    plot_data_scale(summary, DATA_SCALE_STUDIES[study], staging / f"{study}.png")
    cells = points.groupby(["model", "trajectories"])
    wide = cells.agg(seeds=("seed", "count"), minutes=("minutes", "mean")).reset_index()
    wide["minutes"] = wide["minutes"].map(lambda m: f"{m:.1f}")
    for quantity in QUANTITIES:
        wide[quantity] = cells[quantity].agg(mean_sd).to_numpy()
    largest = points.loc[points.groupby("model")["trajectories"].idxmax()]
    by_id = runs.set_index("run_id", drop=False)
    costs = cost_table({row.model: by_id.loc[row.run_id] for row in largest.itertuples()}, logger)
    median_minutes = points.groupby("model")["minutes"].median()
    costs["minutes"] = [f"{median_minutes[model]:.1f}" for model in costs["model"]]
    step = costs.set_index("model")["median step (µs)"].astype(float)
    conclusion = data_scale_conclusion(
        summary, median_minutes["lstm"] / median_minutes["mlp"], step["lstm"] / step["mlp"]
    )
    presets = ", ".join(f"{m}: experiment={p}" for m, p in points.groupby("model")["preset"].first().items())
    units = ", ".join(f"{q} {u}" for q, (_, u) in QUANTITIES.items())
    text = (
        f"## {study}: {DATA_SCALE_STUDIES[study]}\n\n`stewart-sweep sweeps/{study}.yaml` ({presets});"
        f" {grid_progress(study, runs)} Test RMSE over all steps of each run's own held-out trajectories"
        " (15 % of its data), pooled over a"
        f" quantity's channels, mean ± sd over seeds ({units}). The paper's (Tables 7-9, 100 trajectories): "
        + ", ".join(f"{q} {paper_rmse(q):.3g}" for q in QUANTITIES)
        + ".\n\n"
        + markdown(wide)
        + f"\n![{study}]({study}.png)\n\nFitted slope of log RMSE against log trajectories:\n\n"
        + markdown(scale_slopes(summary))
        + "\nLSTM RMSE / MLP RMSE (below 1: the LSTM is better):\n\n"
        + markdown(lstm_against_mlp(summary))
        + "\nCost: median wall minutes a run over the study (data, training and evaluation), parameters, and"
        " the compiled streaming step of each model's largest-data run, the two measured one after the other"
        " when this report was written:\n\n"
        + markdown(costs.drop(columns=["run", "epochs"]))
        + "\n**Conclusion.** "
        + conclusion
        + "\n"
    )
    return text, summary.assign(study=study)


def build_data_scale_report(out: Path, logger: LoggerSpec) -> Path:
    """Write data_scale.md, data_scale.csv and a figure a study into `out`; returns the Markdown path."""
    runs = {study: study_runs(study) for study in DATA_SCALE_STUDIES}
    found = {study: frame for study, frame in runs.items() if not frame.empty}
    if "data_scale" not in found:
        raise LookupError(
            f"no finished runs of study data_scale in {mlflow.get_tracking_uri()}:"
            " run `stewart-sweep sweeps/data_scale.yaml` first"
        )
    with staged(out) as staging:
        sections, summaries = [], []
        for study, frame in found.items():
            text, summary = data_scale_section(study, frame, logger, staging)
            sections.append(text)
            summaries.append(summary)
        pd.concat(summaries).to_csv(staging / "data_scale.csv", index=False, float_format="%.6g")
        commits = sorted({str(c) for frame in found.values() for c in frame["tags.git_commit"]})
        write_markdown(
            staging / "data_scale.md",
            "Accuracy against data: the best MLP and the best LSTM, from MLflow",
            sections,
            pd.concat(found.values()),
            studies=", ".join(f"{s} ({len(f)} runs)" for s, f in found.items()),
            trained_at_commits=", ".join(commits),
            tracking_uri=mlflow.get_tracking_uri(),
            MLflow_run_ids=", ".join(sorted(r for f in found.values() for r in f["run_id"])),
        )
    return out / "data_scale.md"


# The generalization report: the learned models of these presets on every family of a suite.
GENERALIZATION_PRESETS = {"paper": "paper LSTM", "best": "best MLP", "mixture": "mixture MLP"}
# Models trained through the encoder sensor model: in the report when the store has them scored.
SENSOR_PRESETS = {
    "encoder_mlp": "encoder MLP",
    "encoder_lstm": "encoder LSTM",
    "encoder_lstm_lengths": "encoder LSTM on lengths",
}
LABELS = GENERALIZATION_PRESETS | SENSOR_PRESETS
GENERALIZATION_SUITE = "generalization"
GENERALIZATION_GOAL = 2.0  # G1: within 2x of the model's own in-distribution RMSE on every family and row
# G2: the best learned rate estimator at least 2x better than NR + filter on the training process, no worse
# on the other families, with a pose within 1.5x of NR's. G3: the lengths-only LSTM the best at 10 µm.
FILTER_GOAL, POSE_GOAL, G3_SENSOR = 2.0, 1.5, "encoder_10um"
# The report's four quantities, pooled over their channels (as Table 7 pools x, y and z), in table units.
QUANTITIES = {
    "position": ("position", "m"),
    "attitude": (("roll", "pitch", "yaw"), "deg"),
    "velocity": (("vx", "vy", "vz"), "m/s"),
    "acceleration": (("ax", "ay", "az"), "m/s²"),
}


def suite_score(
    run: pd.Series, estimator: str, family: str, channel: str, sensor: str = "ideal", metric: str = "rmse"
) -> float:
    """One logged suite score of `run`, RMSE over all steps by default (NaN if it has none)."""
    return float(run.get(f"metrics.{metric_name(estimator, family, sensor, metric, channel)}", math.nan))


def pooled_rmse(score: Callable[[str], float], quantity: str) -> float:
    """RMSE of a quantity over its channels from each channel's RMSE `score`: the root of their mean square
    (equal sample counts)."""
    names, _ = QUANTITIES[quantity]
    if isinstance(names, str):
        return score(names)
    return math.sqrt(np.mean([score(c) ** 2 for c in names]))


def pooled(
    run: pd.Series, estimator: str, family: str, quantity: str, sensor: str = "ideal", metric: str = "rmse"
) -> float:
    """A suite score of a quantity, pooled over its channels (:func:`pooled_rmse`)."""
    return pooled_rmse(lambda c: suite_score(run, estimator, family, c, sensor, metric), quantity)


def generalization_runs(run_ids: Sequence[str]) -> dict[str, pd.Series]:
    """The runs compared, by preset: those named, else the latest finished run of each preset with suite scores
    (GENERALIZATION_PRESETS must have one; SENSOR_PRESETS join when they do), the exact-input models last."""
    if run_ids:
        runs = [find_run(run_id) for run_id in run_ids]
        return {str(run["tags.experiment_preset"]): run for run in runs}
    found = {}
    marker = f"metrics.{metric_name('model', 'sine', 'ideal', 'rmse', 'position')}"
    for preset in (*SENSOR_PRESETS, *GENERALIZATION_PRESETS):
        runs = mlflow.search_runs(
            search_all_experiments=True,
            filter_string=f"tags.experiment_preset = '{preset}' and attributes.status = 'FINISHED'",
            order_by=["attributes.start_time DESC"],
        )
        scored = runs[runs[marker].notna()] if marker in runs else runs.iloc[:0]
        if not scored.empty:
            found[preset] = scored.iloc[0]
        elif preset in GENERALIZATION_PRESETS:
            raise LookupError(
                f"no finished experiment={preset} run with suite scores in {mlflow.get_tracking_uri()}: run"
                f" `stewart-train experiment={preset}`, then `stewart-evaluate run=<id> suite={GENERALIZATION_SUITE}`"
            )
    return found


def estimator_columns(runs: dict[str, pd.Series], hybrids: Sequence[str] = ()) -> dict[str, tuple[pd.Series, str]]:
    """Column label -> (run, estimator): each learned model, then NR, NR + filter, and the hybrid of each of the
    presets `hybrids` (default: of the last model)."""
    columns = {LABELS.get(preset, preset): (run, "model") for preset, run in runs.items()}
    last = list(runs.values())[-1]
    columns["Newton-Raphson"] = (last, "newton_raphson")
    columns["NR + filter"] = (last, "newton_raphson_filter")
    for preset in hybrids or list(runs)[-1:]:
        columns[f"hybrid ({LABELS.get(preset, preset)} + NR)"] = (runs[preset], "hybrid")
    return columns


def sensor_columns(runs: dict[str, pd.Series]) -> dict[str, tuple[pd.Series, str]]:
    """The sensor section's estimators: every model, NR, NR + filter, and the hybrid of each sensor-trained model
    (of the last model when there is none)."""
    return estimator_columns(runs, [p for p in runs if p in SENSOR_PRESETS])


def sensor_tables(runs: dict[str, pd.Series], sensors: Sequence[str], family: str = "sine") -> dict[str, pd.DataFrame]:
    """Per quantity: rows sensor model, columns estimator, pooled RMSE after the warm-up on one family, in table
    units: a causal filter's start-up, like the LSTM's, is left out."""
    columns = sensor_columns(runs)
    return {
        quantity: pd.DataFrame(
            {
                label: [pooled(run, est, family, quantity, s, "rmse_after_warmup") for s in sensors]
                for label, (run, est) in columns.items()
            },
            index=pd.Index(sensors, name="sensor"),
        )
        for quantity in QUANTITIES
    }


def plot_against_resolution(runs: dict[str, pd.Series], suite: SuiteSpec, path: Path, family: str = "sine") -> None:
    """Velocity and acceleration RMSE after the warm-up on `family` against encoder resolution, one line an
    estimator."""
    encoders = sorted(
        ((key, s.resolution_um) for key, s in suite.sensors.items() if hasattr(s, "resolution_um")), key=lambda e: e[1]
    )
    fig, axes = plt.subplots(1, 2, figsize=(12, 5.5))
    columns = sensor_columns(runs)
    colours = plt.get_cmap("tab20")(np.linspace(0, 1, 20))
    for ax, quantity in zip(axes, ("velocity", "acceleration"), strict=True):
        for k, (label, (run, estimator)) in enumerate(columns.items()):
            values = [pooled(run, estimator, family, quantity, key, "rmse_after_warmup") for key, _ in encoders]
            style = {"linestyle": "--", "marker": "x"} if estimator == "hybrid" else {"marker": "o"}
            ax.plot([r for _, r in encoders], values, label=label, color=colours[(2 * k) % 20 + k // 10], **style)
        title = f"{quantity} RMSE after the warm-up, {family}"
        ax.set(xscale="log", yscale="log", xlabel="encoder resolution (µm)", title=title)
        ax.set_ylabel(f"RMSE ({QUANTITIES[quantity][1]})")
        ax.grid(True, which="both", alpha=0.3)
    fig.legend(*axes[0].get_legend_handles_labels(), loc="lower center", ncol=4, fontsize=8)
    fig.tight_layout(rect=(0, 0.16, 1, 1))
    fig.savefig(path, dpi=100, **_PNG)
    plt.close(fig)


def headline_tables(runs: dict[str, pd.Series], families: Sequence[str]) -> dict[str, pd.DataFrame]:
    """Per quantity: rows family, columns estimator, pooled RMSE in table units."""
    columns = estimator_columns(runs)
    return {
        quantity: pd.DataFrame(
            {
                label: [pooled(run, estimator, f, quantity) for f in families]
                for label, (run, estimator) in columns.items()
            },
            index=pd.Index(families, name="family"),
        )
        for quantity in QUANTITIES
    }


def in_distribution_ratios(run: pd.Series, families: Sequence[str]) -> pd.DataFrame:
    """Rows family, columns the RMSE rows of Tables 7-9: suite RMSE / the run's own test-split RMSE, and the worst."""
    require(run.to_frame().T, [f"metrics.test/rmse/{c}" for c in TABLE_7_9], "the ratio table")
    table = pd.DataFrame(
        {
            c: [suite_score(run, "model", f, c) / float(run[f"metrics.test/rmse/{c}"]) for f in families]
            for c in TABLE_7_9
        },
        index=pd.Index(families, name="family"),
    )
    table["worst"] = table.max(axis=1)
    return table


def paper_goal_table(runs: dict[str, pd.Series], family: str = "sine") -> pd.DataFrame:
    """Each RMSE row of Tables 7-9 on the sine family: each model's paper RMSE / ours (the goal is ≥ 3)."""
    return pd.DataFrame(
        {
            LABELS.get(p, p): [paper / suite_score(run, "model", family, c) for c, (paper, _) in TABLE_7_9.items()]
            for p, run in runs.items()
        },
        index=pd.Index(list(TABLE_7_9), name="row"),
    )


def plot_family_traces(runs: dict[str, pd.Series], suite: SuiteSpec, logger: LoggerSpec, path: Path) -> None:
    """Per family (rows), trajectory 0 of the suite set: x and its acceleration, truth and each learned estimate."""
    models = {LABELS.get(p, p): load_model(str(run.run_id), logger) for p, run in runs.items()}
    platform = next(iter(models.values())).platform
    families = list(suite.families)
    fig, axes = plt.subplots(len(families), 2, figsize=(12, 2.4 * len(families)), sharex=True, squeeze=False)
    x, ax_channel = TARGET_NAMES.index("x"), TARGET_NAMES.index("ax")
    for row, family in zip(axes, families, strict=True):
        one = replace(suite, families={family: replace(suite.families[family], trajectories=1)})
        inputs, truth = family_set(platform, one, family)
        t = np.arange(truth.shape[1]) * suite.dt
        for ax, c, scale, unit in ((row[0], x, 1e3, "x (mm)"), (row[1], ax_channel, 1.0, "ax (m/s²)")):
            ax.plot(t, truth[0, :, c] * scale, color="black", linewidth=1.6, label="true")
            for label, model in models.items():
                ax.plot(t, model.predict_physical(inputs)[0, :, c] * scale, linewidth=0.9, linestyle="--", label=label)
            ax.set_title(f"{family}: {unit}", fontsize=10)
            ax.grid(True, alpha=0.3)
    for ax in axes[-1]:
        ax.set_xlabel("t (s)")
    axes[0, 0].legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=100, **_PNG)
    plt.close(fig)


def _formatted(frame: pd.DataFrame, digits: str = ".3g") -> pd.DataFrame:
    return frame.map(lambda v: "—" if pd.isna(v) else format(v, digits)).reset_index()


def build_generalization_report(out: Path, logger: LoggerSpec, run_ids: Sequence[str] = ()) -> Path:
    """Write generalization.md with its CSVs and figure into `out` from `logger`'s store; returns the Markdown path."""
    runs = generalization_runs(run_ids)
    last = list(runs.values())[-1]
    suite_yaml = mlflow.artifacts.load_text(f"runs:/{last.run_id}/suite/{GENERALIZATION_SUITE}/suite.yaml")
    suite = SuiteSpec.from_config(OmegaConf.create(suite_yaml))
    families = list(suite.families)
    headline = headline_tables(runs, families)
    # A sensor-trained model's test split is read through its sensor: only exact-input models compare with the
    # suite's exact legs (ratios) or are drawn on them (traces).
    exact = {preset: run for preset, run in runs.items() if preset not in SENSOR_PRESETS}
    ratios = {preset: in_distribution_ratios(run, families) for preset, run in exact.items()}
    goal = paper_goal_table(runs)
    with staged(out) as staging:
        long = pd.concat({q: t for q, t in headline.items()}, names=["quantity"]).reset_index()
        long.to_csv(staging / "generalization.csv", index=False)
        pd.concat(ratios, names=["preset"]).reset_index().to_csv(staging / "generalization_ratios.csv", index=False)
        plot_family_traces(exact, suite, logger, staging / "generalization_traces.png")
        sections = [generalization_goal_section(runs, ratios, goal)]
        if len(exact) < len(runs):
            sections.append(
                "Up to the sensor section, every estimator reads the suite's exact legs (sensor `ideal`). The"
                " encoder models were trained through a 10 µm encoder, so exact legs are off their design: their"
                " setting is the sensor section.\n"
            )
        sections += [
            f"## {quantity} RMSE ({unit})\n\n" + markdown(_formatted(headline[quantity]))
            for quantity, (_, unit) in QUANTITIES.items()
        ]
        sections += [
            f"## {LABELS.get(p, p)}: suite RMSE / its own test-split RMSE\n\n" + markdown(_formatted(r, ".2f"))
            for p, r in ratios.items()
        ]
        sections.append(
            "## Trajectory 0 of each family\n\nx and its acceleration, truth and each exact-input model's estimate.\n\n"
            "![traces](generalization_traces.png)\n"
        )
        sensors = list(suite.sensors)
        by_sensor = sensor_tables(runs, sensors)
        pd.concat(by_sensor, names=["quantity"]).reset_index().to_csv(
            staging / "generalization_sensors.csv", index=False
        )
        plot_against_resolution(runs, suite, staging / "generalization_resolution.png")
        sections.append(
            "## Sensors: the sine family read through each sensor model\n\nRMSE after the warm-up (0.25 s pose,"
            " 0.5 s rates), so the start-up of a causal filter is left out as the LSTM's is. The networks see the"
            " sensor's channels (an encoder's rates from its own causal filter); NR tracks the measured lengths,"
            " with exact pose rates from the measured leg rates; NR + filter puts a causal Savitzky-Golay filter,"
            " tuned on validation trajectories, on NR's poses. The encoder models were trained through a 10 µm"
            " encoder (conf/sensor/encoder.yaml), the others on exact legs. A hybrid refines its network's pose by"
            " NR; on exact legs its pose rates are the exact ones, through an encoder it keeps the network's rates"
            " (NR's pose rates from the encoder's leg rates are the Newton-Raphson column).\n\n"
            + "\n".join(
                f"### {quantity} RMSE ({unit})\n\n" + markdown(_formatted(by_sensor[quantity]))
                for quantity, (_, unit) in QUANTITIES.items()
            )
            + "\n![RMSE against resolution](generalization_resolution.png)\n"
        )
        if any(p in SENSOR_PRESETS for p in runs) and encoder_sensors(suite):
            sections.append(sensor_goal_section(runs, suite))
        write_markdown(
            staging / "generalization.md",
            "Generalization: learned FK on every trajectory family, beside the exact solvers",
            sections,
            pd.DataFrame(list(runs.values())),
            suite=f"{suite.name}: "
            + ", ".join(
                f"{f} ({e.trajectories} × {suite.n_steps} steps, seed {e.seed})" for f, e in suite.families.items()
            ),
            tracking_uri=mlflow.get_tracking_uri(),
            MLflow_run_ids=", ".join(f"{LABELS.get(p, p)} {run.run_id}" for p, run in runs.items()),
        )
    return out / "generalization.md"


def generalization_goal_section(runs: dict[str, pd.Series], ratios: dict[str, pd.DataFrame], goal: pd.DataFrame) -> str:
    """G1 for the mixture model: within 2x of its own in-distribution RMSE everywhere, and ≥ 3x the paper on sine."""
    lines = ["## Goal G1\n"]
    if "mixture" in ratios:
        worst = float(ratios["mixture"]["worst"].max())
        where = ratios["mixture"]["worst"].idxmax()
        sine = float(goal[GENERALIZATION_PRESETS["mixture"]].min())
        met_a, met_b = worst <= GENERALIZATION_GOAL, sine >= GOAL_FACTOR
        lines.append(
            f"- within {GENERALIZATION_GOAL:g}x of its own in-distribution RMSE on every family and RMSE row: worst"
            f" ratio {worst:.2f} ({where}): {'met' if met_a else 'NOT met'};\n"
            f"- on the sine family, every RMSE row at least {GOAL_FACTOR:g}x better than the paper's: worst"
            f" {sine:.1f}x: {'met' if met_b else 'NOT met'}.\n\n"
            f"G1 is {'met' if met_a and met_b else 'NOT met'}."
        )
    lines.append(
        "\nPaper RMSE / ours on the sine family (new trajectories of the paper's process, its test protocol):\n\n"
        + markdown(_formatted(goal, ".1f"))
    )
    return "\n".join(lines) + "\n"


def encoder_sensors(suite: SuiteSpec) -> list[tuple[str, float]]:
    """The suite's encoder sensor models as (key, resolution µm), finest first."""
    found = [(key, s.resolution_um) for key, s in suite.sensors.items() if hasattr(s, "resolution_um")]
    return sorted(found, key=lambda entry: entry[1])


def learned_rate_columns(runs: dict[str, pd.Series]) -> dict[str, tuple[pd.Series, str]]:
    """The sensor section's estimators whose rates are learned (through an encoder): each model and each hybrid."""
    return {
        label: (run, estimator)
        for label, (run, estimator) in sensor_columns(runs).items()
        if estimator in ("model", "hybrid")
    }


def sensor_goal_table(runs: dict[str, pd.Series], suite: SuiteSpec, home: str = "sine") -> pd.DataFrame:
    """G2, per encoder resolution and rate quantity: the best learned estimator on the training process `home`
    (RMSE after the warm-up), NR + filter / it there (goal ≥ 2), its worst RMSE / NR + filter's on the other
    families (goal ≤ 1), and its worst pose RMSE / NR's, position or attitude (goal ≤ 1.5). A model and its
    hybrid share their rates: the better pose breaks the tie."""
    columns, learned = sensor_columns(runs), learned_rate_columns(runs)
    filtered, newton = columns["NR + filter"], columns["Newton-Raphson"]
    others = [f for f in suite.families if f != home]
    rows = []
    for sensor, resolution in encoder_sensors(suite):

        def score(column: tuple[pd.Series, str], family: str, quantity: str, at: str = sensor) -> float:
            return pooled(column[0], column[1], family, quantity, at, "rmse_after_warmup")

        def pose(column: tuple[pd.Series, str], at: str = sensor) -> float:
            return max(score(column, home, q, at) / score(newton, home, q, at) for q in ("position", "attitude"))

        for quantity in ("velocity", "acceleration"):
            label = min(learned, key=lambda name, q=quantity: (score(learned[name], home, q), pose(learned[name])))
            best = learned[label]
            factor = score(filtered, home, quantity) / score(best, home, quantity)
            elsewhere = max((score(best, f, quantity) / score(filtered, f, quantity) for f in others), default=math.nan)
            met = factor >= FILTER_GOAL and not elsewhere > 1.0 and pose(best) <= POSE_GOAL
            rows.append(
                {
                    "resolution_um": resolution,
                    "quantity": quantity,
                    "best learned": label,
                    "RMSE": score(best, home, quantity),
                    "NR + filter": score(filtered, home, quantity),
                    "filter / learned": factor,
                    "worst other family, learned / filter": elsewhere,
                    "pose / NR's": pose(best),
                    "G2": "met" if met else "NOT met",
                }
            )
    return pd.DataFrame(rows)


def sensor_goal_section(runs: dict[str, pd.Series], suite: SuiteSpec, home: str = "sine") -> str:
    """G2 (:func:`sensor_goal_table`) and G3: is the lengths-only LSTM the best acceleration estimator at 10 µm?"""
    table = sensor_goal_table(runs, suite, home)
    g2 = "met" if (table["G2"] == "met").all() else "NOT met"
    lines = [
        "## Goals G2 and G3: learned rate estimators against NR + a tuned causal filter\n",
        f"G2, at every encoder resolution: the best learned estimator of velocity and of acceleration (a model, or"
        f" its hybrid: the same rates, NR's pose) at least {FILTER_GOAL:g}x better than NR + filter on the training"
        f" process ({home}), no worse on the other families, with a pose within {POSE_GOAL:g}x of NR's. RMSE after"
        " the warm-up, in table units.\n",
        markdown(table.map(lambda v: format(v, ".3g") if isinstance(v, float) else v)),
        f"\nG2 is {g2}.\n",
    ]
    lengths_only = SENSOR_PRESETS["encoder_lstm_lengths"]
    columns = sensor_columns(runs)
    if lengths_only in columns and G3_SENSOR in suite.sensors:
        scores = {
            label: pooled(run, est, home, "acceleration", G3_SENSOR, "rmse_after_warmup")
            for label, (run, est) in columns.items()
        }
        best = min(scores, key=scores.__getitem__)
        ratio = scores[lengths_only] / scores[best]
        verdict = (
            "met" if best == lengths_only else f"NOT met: it is {ratio:.3g}x the best, {best} ({scores[best]:.3g})"
        )
        lines.append(
            f"G3, the {lengths_only} the best acceleration estimator at {G3_SENSOR} on {home}: its RMSE"
            f" {scores[lengths_only]:.3g} m/s²; G3 is {verdict}.\n"
        )
    return "\n".join(lines)


def main(argv: Sequence[str] | None = None) -> None:
    parser = argparse.ArgumentParser(
        prog="stewart-report", description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    parser.add_argument("--study", action="append", help=f"study names (default: {', '.join(STUDIES)})")
    parser.add_argument("--out", type=Path, default=Path("reports"), help="output folder (default reports/)")
    parser.add_argument(
        "--reference", help="MLflow run id for Tables 7-9 (default: 3 × 32, B, seed 0 of ablation_arch)"
    )
    parser.add_argument(
        "--best",
        nargs="?",
        const="latest",
        metavar="RUN_ID",
        help="write best.md instead, for this experiment=best run (default: the latest one)",
    )
    parser.add_argument(
        "--generalization",
        action="store_true",
        help="write generalization.md instead: the paper, best and mixture runs on every trajectory family",
    )
    parser.add_argument(
        "--best-lstm",
        metavar="RUN_ID",
        help="with --best: the experiment=best_lstm run (default: the latest one, if any)",
    )
    parser.add_argument(
        "--data-scale",
        action="store_true",
        help="write data_scale.md instead: RMSE against trajectories from the data_scale studies",
    )
    parser.add_argument(
        "--run",
        action="append",
        default=[],
        help="with --generalization: a run to compare (default: the latest"
        " paper, best and mixture runs with suite scores; the last one named also gives NR and the hybrid)",
    )
    parser.add_argument("--tracking-uri", help="MLflow store (default: the composed logger config's)")
    parser.add_argument(
        "overrides", nargs="*", help="Hydra overrides, e.g. logger.tracking_uri=sqlite:///other.db (before --best)"
    )
    args = parser.parse_args(argv)
    try:
        logger = LoggerSpec.from_config(compose(args.overrides).logger)
        logger = replace(logger, tracking_uri=args.tracking_uri) if args.tracking_uri else logger
        mlflow.set_tracking_uri(logger.uri)
        if args.generalization:
            path = build_generalization_report(args.out, logger, args.run)
        elif args.data_scale:
            path = build_data_scale_report(args.out, logger)
        elif args.best:
            path = build_best_report(args.out, logger, None if args.best == "latest" else args.best, args.best_lstm)
        else:
            path = build_report(args.study or list(STUDIES), args.out, args.reference)
    except (LookupError, ValueError, HydraException) as error:
        parser.exit(2, f"stewart-report: {error}\n")
    print(f"wrote {path}")


if __name__ == "__main__":
    main()
