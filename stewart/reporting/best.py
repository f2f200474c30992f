"""``best.md``: the ``experiment=best`` and ``experiment=best_lstm`` runs against their goal, their cost, and the
studies that chose them."""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

import mlflow
import pandas as pd

from stewart.core.atomic import staged
from stewart.core.paper import TABLE_7_9
from stewart.core.tables import markdown
from stewart.deploy.registry import register_champion
from stewart.reporting.common import (
    GOAL_FACTOR,
    _param,
    copy_figures,
    cost_table,
    grid_progress,
    minutes,
    require,
    write_markdown,
)
from stewart.tracking.queries import find_run, latest_preset_run, study_runs
from stewart.tracking.spec import LoggerSpec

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


def build_best_report(
    out: Path, logger: LoggerSpec, best_run: str | None = None, best_lstm: str | None = None, champion: bool = False
) -> Path:
    """Write best.md (with its CSVs and the runs' figures) into `out`: the best MLP (`best_run`, else the latest)
    and, when the store has one, the best LSTM (`best_lstm`, else the latest) against the goal, their cost, and the
    studies that chose them; with `champion`, register the MLP's run as ``models:/stewart-fk@champion``. Returns
    the Markdown path."""
    run = find_run(best_run) if best_run is not None else latest_best_run()
    lstm = find_run(best_lstm) if best_lstm is not None else latest_preset_run("best_lstm")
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
        write_markdown(
            staging / "best.md",
            "experiment=best and experiment=best_lstm against Tables 7-9, from MLflow",
            sections,
            pd.concat([run.to_frame().T, *([lstm.to_frame().T] if lstm is not None else []), ablation, search]),
            tracking_uri=mlflow.get_tracking_uri(),
        )
    if champion:
        register_champion(logger, str(run.run_id))
    return out / "best.md"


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
