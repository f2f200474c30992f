"""``ablations.md``: the paper's Tables 3, 4 and 7-9 and their figures, rebuilt from the ablation studies' runs."""

from __future__ import annotations

import math
from collections.abc import Sequence
from pathlib import Path

import matplotlib.pyplot as plt
import mlflow
import numpy as np
import pandas as pd

from stewart.core.atomic import staged
from stewart.core.metrics import grade, overall_grade
from stewart.core.paper import TABLE_3, TABLE_4, TABLE_7_9
from stewart.core.plots import save_figure
from stewart.core.tables import markdown
from stewart.reporting.common import MSE_COLUMNS, copy_figures, mean_sd, number_cell, require, write_markdown
from stewart.tracking.queries import find_run, study_runs

STUDIES = ("ablation_arch", "ablation_loss")


WEIGHT_COLUMNS = ("params.loss.pose", "params.loss.velocity", "params.loss.acceleration")  # ω_p, ω_v, ω_a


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
                "paper val MSE": number_cell(paper_val),
                **{f"test MSE {g}": mean_sd(cell[c]) for g, c in MSE_COLUMNS.items()},
                "s/epoch": mean_sd(cell["metrics.test/median_epoch_time_s"]),
                "paper s/epoch (GPU)": number_cell(paper_time),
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
            row[f"paper {group}"] = number_cell(paper_value)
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
    save_figure(fig, path)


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
    save_figure(fig, path)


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


def build_report(out: Path, studies: Sequence[str] | None = None, reference: str | None = None) -> Path:
    """Write ablations.md, the table CSVs and the figures for `studies` (default: STUDIES) into `out`; returns the
    Markdown path."""
    runs = {study: study_runs(study) for study in studies or STUDIES}
    arch = runs.get("ablation_arch", pd.DataFrame())
    loss = runs.get("ablation_loss", pd.DataFrame())
    ref = reference_run(arch, reference)
    with staged(out) as staging:
        sections = [
            *([table_3_section(arch, staging)] if not arch.empty else []),
            *([table_4_section(loss, staging)] if not loss.empty else []),
            *([tables_7_9_section(ref, staging)] if ref is not None else []),
        ]
        write_markdown(
            staging / "ablations.md",
            "Ablations of Li & Li (2026), rebuilt from MLflow",
            sections
            or ["No finished runs of these studies in this store: run `stewart-sweep sweeps/<study>.yaml` first.\n"],
            pd.concat([*runs.values(), *([ref.to_frame().T] if ref is not None else [])]).drop_duplicates("run_id"),
            studies=", ".join(f"{s} ({len(runs[s])} runs)" for s in studies),
            tracking_uri=mlflow.get_tracking_uri(),
        )
    return out / "ablations.md"
