"""``rate_gate_curve.md``: the rate estimator after NR against its training data (docs/evaluation.md, "Where
learning pays"), from the rate_gate_curve study and, where the store holds it, the rate_gate study's 10 µm run:
steady-state bar / estimator per family against the training trajectories a family, and what each point cost.

Its own report, apart from ``rate_gate.md``, because its study is the longest of the estimator's (its largest point
alone simulates 8,333 trajectories): rebuilding the curve should not need every other study rerun, nor the other
studies the curve."""

from __future__ import annotations

import json
from pathlib import Path

import matplotlib.pyplot as plt
import mlflow
import pandas as pd
from scipy.stats import gmean

from stewart.core.atomic import staged
from stewart.core.plots import save_figure
from stewart.core.sensors import HEADLINE_RESOLUTION_UM
from stewart.core.tables import markdown
from stewart.reporting.common import minutes, write_markdown
from stewart.reporting.rate_gate_goals import STUDY, generalization, study_scores
from stewart.tracking.queries import study_runs

CURVE_STUDY = "rate_gate_curve"  # sweeps/rate_gate_curve.yaml
CURVE_RESOLUTION = HEADLINE_RESOLUTION_UM  # µm: the curve's encoder, and the rate_gate study's run that joins it
FILE = "rate_gate_curve.md"
FIGURE = "rate_gate_learning_curve.png"


def per_family(runs: pd.DataFrame) -> pd.Series:
    """Each run's training trajectories a family of its mixture, about (the split's training share of
    data.n_trajectories over the members its params weigh), by run id."""
    families = runs.filter(like="params.trajectory.weights.").notna().sum(axis=1)
    share = runs["params.data.split"].map(lambda split: json.loads(split)[0])
    return (runs["params.data.n_trajectories"].astype(int) * share / families).set_axis(runs["run_id"])


def curve_scores(scores: pd.DataFrame, runs: pd.DataFrame) -> pd.DataFrame:
    """The generalization suite's steady-state rows at CURVE_RESOLUTION, each with its run's training
    trajectories a family (:func:`per_family` of `runs`) as ``per_family``."""
    part = generalization(scores, "steady")
    part = part[part["resolution_um"] == CURVE_RESOLUTION]
    return part.assign(per_family=part["run_id"].map(per_family(runs)))


def acceleration_table(part: pd.DataFrame) -> pd.DataFrame:
    """bar / estimator, acceleration, a row a point of the curve (:func:`curve_scores`) and a column a family."""
    acceleration = part[part["group"] == "acceleration"]
    return acceleration.pivot_table(index="per_family", columns="family", values="bar / estimator")


def group_table(part: pd.DataFrame) -> pd.DataFrame:
    """The geometric mean over the families of bar / estimator, a row a point of the curve and a column a rate
    group: whether more data pays in every group, not only in the acceleration above."""
    return part.pivot_table(index="per_family", columns="group", values="bar / estimator", aggfunc=gmean)


def beats_from(table: pd.DataFrame) -> float | None:
    """The fewest trajectories a family from which on bar / estimator in `table` (:func:`acceleration_table`)
    is above 1 on every family at every larger point too; None where the largest point loses somewhere."""
    winning = (table > 1.0).all(axis=1)[::-1].cummin()[::-1]
    return float(winning.idxmax()) if winning.any() else None


def beats_sentence(table: pd.DataFrame) -> str:
    """:func:`beats_from` of `table` in words, with the points below it that lose and on which families."""
    start = beats_from(table)
    if start is None:
        return "At its largest point the estimator still loses to the bar on some family's acceleration."
    loses = table[table.index < start] <= 1.0
    losing = [f"{', '.join(loses.columns[row])} at {point:.0f}" for point, row in loses.iterrows() if row.any()]
    lost = f"; below that, it loses on {'; '.join(losing)}" if losing else ""
    return (
        f"From {start:.0f} trajectories a family on, the estimator beats the bar on every family's acceleration{lost}."
    )


def plot_curve(table: pd.DataFrame, path: Path) -> None:
    """`table` (:func:`acceleration_table`) as a line a family against the trajectories a family, into `path`."""
    fig, ax = plt.subplots(figsize=(6.5, 4.2))
    for family in table.columns:
        ax.plot(table.index, table[family], marker="o", label=family)
    ax.axhline(1.0, color="grey", linestyle="--", linewidth=1)
    ax.set(xscale="log", yscale="log", xlabel="training trajectories a family (about)")
    ax.set(ylabel="NR + the strongest bar / estimator, acceleration", title=f"steady state, {CURVE_RESOLUTION:g} µm")
    ax.grid(True, which="both", alpha=0.3)
    ax.legend(fontsize=8)
    fig.tight_layout()
    save_figure(fig, path, dpi=100)


def point_table(runs: pd.DataFrame) -> pd.DataFrame:
    """Each point's run, its study, its trajectories in all and a family, and its wall minutes (data, fit, gate
    and suite scores), in order of the data."""
    table = pd.DataFrame(
        {
            "trajectories a family": per_family(runs).to_numpy().round().astype(int),
            "trajectories": runs["params.data.n_trajectories"].astype(int).to_numpy(),
            "study": runs["tags.study"].to_numpy(),
            "run": runs["run_id"].to_numpy(),
            "minutes": [round(minutes(run), 1) for _, run in runs.iterrows()],
        }
    )
    return table.sort_values("trajectories", kind="stable").reset_index(drop=True)


def shown(table: pd.DataFrame) -> pd.DataFrame:
    """A curve table with its ratios to two places and its points as whole trajectories a family."""
    table = table.map(lambda v: f"{v:.2f}")
    table.index = [f"{v:.0f}" for v in table.index]
    return table.rename_axis("trajectories a family").reset_index()


def curve_runs() -> pd.DataFrame:
    """The curve study's runs, and the rate_gate study's run at CURVE_RESOLUTION where the store holds one;
    LookupError without the former."""
    curve = study_runs(CURVE_STUDY)
    if curve.empty:
        raise LookupError(
            f"no finished runs of study {CURVE_STUDY} in {mlflow.get_tracking_uri()}:"
            f" run `stewart-sweep sweeps/{CURVE_STUDY}.yaml`"
        )
    home = study_runs(STUDY)
    if not home.empty:
        home = home[home["params.sensor.resolution_um"].astype(float) == CURVE_RESOLUTION].tail(1)
    return pd.concat([curve, home], ignore_index=True)


def curve_sections(staging: Path) -> tuple[list[str], pd.DataFrame]:
    """The report's sections and figure (into `staging`), and the runs it reads."""
    runs = curve_runs()
    part = curve_scores(study_scores(runs), runs)
    acceleration = acceleration_table(part)
    plot_curve(acceleration, staging / FIGURE)
    home = f" and the `{STUDY}` study's {CURVE_RESOLUTION:g} µm run" if (runs["tags.study"] == STUDY).any() else ""
    sections = [
        "## Learning curve\n\n"
        "Steady-state acceleration, the strongest bar tuned per family over the estimator, at"
        f" {CURVE_RESOLUTION:g} µm, against the"
        f" training trajectories a family (`sweeps/{CURVE_STUDY}.yaml`{home}), scored on the generalization suite"
        f" as `rate_gate.md` scores it (the sweep's file says how its points' data and steps were chosen).\n\n"
        + markdown(shown(acceleration))
        + f"\n{beats_sentence(acceleration)}\n"
        + f"\n![learning curve]({FIGURE})\n",
        "## Every rate group\n\nThe geometric mean over the generalization families of bar / estimator at steady"
        " state, a column a rate group.\n\n" + markdown(shown(group_table(part))),
        "## The points\n\n" + markdown(point_table(runs)),
    ]
    return sections, runs


def build_rate_gate_curve_report(out: Path) -> Path:
    """Write rate_gate_curve.md and its figure into `out`; returns the Markdown path."""
    with staged(out) as staging:
        sections, runs = curve_sections(staging)
        write_markdown(
            staging / FILE,
            "The rate estimator after NR against its training data: the learning curve, from MLflow",
            sections,
            runs,
            trained_at_commits=", ".join(sorted({str(c) for c in runs["tags.git_commit"]})),
            tracking_uri=mlflow.get_tracking_uri(),
        )
    return out / FILE
