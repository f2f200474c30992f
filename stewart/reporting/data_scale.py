"""``data_scale.md``: test RMSE against the number of training trajectories, from the data-scale studies, with
fitted slopes and cost."""

from __future__ import annotations

from pathlib import Path

import matplotlib.pyplot as plt
import mlflow
import numpy as np
import pandas as pd

from stewart.core.atomic import staged
from stewart.core.paper import TABLE_7_9
from stewart.core.plots import save_figure
from stewart.core.tables import markdown
from stewart.reporting.common import cost_table, grid_progress, mean_sd, minutes, require, write_markdown
from stewart.reporting.scores import QUANTITIES, pooled_rmse
from stewart.tracking.queries import study_runs
from stewart.tracking.spec import LoggerSpec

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
            if cell["trajectories"].nunique() < 2:  # a slope needs two sizes
                row[quantity] = "—"
                continue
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
    save_figure(fig, path, dpi=100)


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
        )
    return out / "data_scale.md"
