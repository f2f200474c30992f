"""``stewart-report``: the paper's Tables 3, 4 and 7-9 and figures, rebuilt from MLflow runs, beside the paper's.

    stewart-report [--study ablation_arch --study ablation_loss] [--out reports/] [--reference RUN_ID]

Reads the child runs of each study with ``mlflow.search_runs`` and writes
``ablations.md``, one CSV a table and the PNG figures. The same runs give the
same bytes, apart from the date in the header.
"""

from __future__ import annotations

import argparse
import math
import shutil
import tempfile
from collections.abc import Sequence
from pathlib import Path

import matplotlib

matplotlib.use("Agg")

import matplotlib.pyplot as plt
import mlflow
import numpy as np
import pandas as pd

from stewart.metrics import grade, overall_grade
from stewart.paper import TABLE_3, TABLE_4, TABLE_7_9
from stewart.provenance import report_header
from stewart.tracking import LoggerSpec

STUDIES = ("ablation_arch", "ablation_loss")
MSE_COLUMNS = {
    "pose": "metrics.test/mse/pose",
    "velocity": "metrics.test/mse/velocity",
    "acceleration": "metrics.test/mse/acceleration",
}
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
    rows = []
    keys = ["params.model.num_layers", "params.model.hidden_size"]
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
    """Loss-weight schemes: physical test MSE per group over seeds, beside Table 4."""
    rows = []
    for scheme, cell in runs.groupby("params.loss.name", sort=False):
        weights, *paper = TABLE_4.get(str(scheme), ((math.nan,) * 3, math.nan, math.nan, math.nan))
        row = {"scheme": scheme, "weights": " : ".join(f"{w:g}" for w in weights), "seeds": len(cell)}
        for (group, column), paper_value in zip(MSE_COLUMNS.items(), paper, strict=True):
            row[f"{group} MSE"] = mean_sd(cell[column])
            row[f"paper {group}"] = _number(paper_value)
        rows.append(row)
    return pd.DataFrame(rows).sort_values("scheme").reset_index(drop=True)


def tables_7_9(run: pd.Series) -> pd.DataFrame:
    """The reference run's RMSE, Max Error after the warm-up, phase delay and grade, beside Tables 7-9."""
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


def reference_run(arch: pd.DataFrame, run_id: str | None) -> pd.Series | None:
    """The run named, else the 3 × 32, weights B, seed 0 run of the architecture study."""
    if run_id is not None:
        found = mlflow.search_runs(search_all_experiments=True, filter_string=f"attributes.run_id = '{run_id}'")
        if found.empty:
            raise LookupError(f"no MLflow run {run_id!r} in {mlflow.get_tracking_uri()}")
        return found.iloc[0]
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


def markdown(frame: pd.DataFrame) -> str:
    """A DataFrame as a Markdown table, cells as they print."""
    header = "| " + " | ".join(map(str, frame.columns)) + " |"
    rule = "|" + "---|" * len(frame.columns)
    body = ["| " + " | ".join(map(str, row)) + " |" for row in frame.itertuples(index=False)]
    return "\n".join([header, rule, *body]) + "\n"


def build_report(studies: Sequence[str], out: Path, reference: str | None = None) -> Path:
    """Write ablations.md, the table CSVs and the figures for `studies` into `out`; returns the Markdown path."""
    runs = {study: study_runs(study) for study in studies}
    sections, run_ids = [], []
    with tempfile.TemporaryDirectory() as tmp:
        staging = Path(tmp)
        arch = runs.get("ablation_arch", pd.DataFrame())
        if not arch.empty:
            t3 = table_3(arch)
            t3.to_csv(staging / "table3.csv", index=False)
            plot_validation_curves(arch, staging / "validation_loss_by_cell.png")
            plot_mse_vs_layers(arch, staging / "mse_vs_layers.png")
            sections.append(
                "## Table 3: layers × units\n\nValidation loss is eq. 3-8 in normalised space (the paper's column is"
                " most likely its pose MSE, PAPER.md §3.4); test MSEs are physical (m², (m/s)², (m/s²)²) over the"
                " 18 channels' groups; s/epoch is the median epoch on this CPU, validation included, against the"
                " paper's RTX 3060.\n\n"
                + markdown(t3)
                + "\n![validation loss](validation_loss_by_cell.png)\n\n![MSE vs layers](mse_vs_layers.png)\n"
            )
        loss = runs.get("ablation_loss", pd.DataFrame())
        if not loss.empty:
            t4 = table_4(loss)
            t4.to_csv(staging / "table4.csv", index=False)
            sections.append(
                "## Table 4: loss weights\n\nPhysical test MSE per group, mean ± sd over seeds.\n\n" + markdown(t4)
            )
        ref = reference_run(arch, reference)
        if ref is not None:
            t79 = tables_7_9(ref)
            t79.to_csv(staging / "tables_7_9.csv", index=False)
            figures = []
            for name in ("loss_curve.png", "pose.png", "velocity_acceleration.png"):
                local = mlflow.artifacts.download_artifacts(
                    run_id=ref.run_id, artifact_path=name, dst_path=str(staging / "dl")
                )
                shutil.copyfile(local, staging / f"reference_{name}")
                figures.append(f"![{name}](reference_{name})")
            shutil.rmtree(staging / "dl")
            sections.append(
                f"## Tables 7–9: reference run {ref.run_id}\n\n3 × 32, weights B, seed 0. RMSE over all steps;"
                " Max Error and phase delay after the warm-up (0.25 s pose, 0.5 s rates);"
                " positions in m, angles in degrees.\n\n" + markdown(t79) + "\n" + "\n\n".join(figures) + "\n"
            )
            run_ids.append(str(ref.run_id))
        for frame in runs.values():
            run_ids.extend(sorted(frame["run_id"]) if not frame.empty else [])
        header = report_header(
            "Ablations of Li & Li (2026), rebuilt from MLflow",
            packages=("torch", "lightning", "mlflow", "optuna"),
            studies=", ".join(f"{s} ({len(runs[s])} runs)" for s in studies),
            tracking_uri=mlflow.get_tracking_uri(),
            MLflow_run_ids=", ".join(dict.fromkeys(run_ids)) or "none",
        )
        if not sections:
            sections.append(
                "No finished runs of these studies in this store: run `stewart-sweep sweeps/<study>.yaml` first.\n"
            )
        (staging / "ablations.md").write_text(header + "\n" + "\n".join(sections))
        out.mkdir(parents=True, exist_ok=True)
        for item in staging.iterdir():
            shutil.copyfile(item, out / item.name)
    return out / "ablations.md"


def main(argv: Sequence[str] | None = None) -> None:
    parser = argparse.ArgumentParser(
        prog="stewart-report", description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    parser.add_argument("--study", action="append", help=f"study names (default: {', '.join(STUDIES)})")
    parser.add_argument("--out", type=Path, default=Path("reports"), help="output folder (default reports/)")
    parser.add_argument(
        "--reference", help="MLflow run id for Tables 7-9 (default: 3 × 32, B, seed 0 of ablation_arch)"
    )
    parser.add_argument("--tracking-uri", help="MLflow store (default: the logger config's)")
    args = parser.parse_args(argv)
    mlflow.set_tracking_uri(args.tracking_uri or LoggerSpec().uri)
    path = build_report(args.study or list(STUDIES), args.out, args.reference)
    print(f"wrote {path}")


if __name__ == "__main__":
    main()
