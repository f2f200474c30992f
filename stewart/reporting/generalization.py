"""``generalization.md``: the learned models on every family of the generalization suite, beside Newton-Raphson,
NR + filter and the hybrid, and through every sensor model."""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import replace
from pathlib import Path

import matplotlib.pyplot as plt
import mlflow
import numpy as np
import pandas as pd
from omegaconf import OmegaConf

from stewart.core.atomic import staged
from stewart.core.channels import TARGET_NAMES
from stewart.core.paper import TABLE_7_9
from stewart.core.plots import save_figure
from stewart.core.tables import markdown
from stewart.data.suite import SuiteSpec, family_set
from stewart.model.checkpoints import load_model
from stewart.reporting.common import GOAL_FACTOR, formatted_cells, require, write_markdown
from stewart.reporting.nr_filter import filter_study_runs, generalization_filter_sections, learned_filter_column
from stewart.reporting.scores import (
    GENERALIZATION_PRESETS,
    LABELS,
    QUANTITIES,
    SENSOR_PRESETS,
    encoder_sensors,
    estimator_columns,
    pooled,
    sensor_columns,
    suite_score,
)
from stewart.reporting.sensor_goals import sensor_goal_section
from stewart.solvers.bar import bar_words
from stewart.tracking.queries import find_run, preset_runs
from stewart.tracking.spec import LoggerSpec
from stewart.training.evaluate import metric_name

GENERALIZATION_SUITE = "generalization"


GENERALIZATION_GOAL = 2.0  # G1: within 2x of the model's own in-distribution RMSE on every family and row


def generalization_runs(run_ids: Sequence[str]) -> dict[str, pd.Series]:
    """The runs compared, by preset: those named, else the latest finished run of each preset with suite scores
    (GENERALIZATION_PRESETS must have one; SENSOR_PRESETS join when they do), the exact-input models last."""
    if run_ids:
        runs = [find_run(run_id) for run_id in run_ids]
        return {str(run["tags.experiment_preset"]): run for run in runs}
    found = {}
    marker = f"metrics.{metric_name('model', 'sine', 'ideal', 'rmse', 'position')}"
    for preset in (*SENSOR_PRESETS, *GENERALIZATION_PRESETS):
        runs = preset_runs(preset)
        scored = runs[runs[marker].notna()] if marker in runs else runs.iloc[:0]
        if not scored.empty:
            found[preset] = scored.iloc[0]
        elif preset in GENERALIZATION_PRESETS:
            raise LookupError(
                f"no finished experiment={preset} run with suite scores in {mlflow.get_tracking_uri()}: run"
                f" `stewart-train experiment={preset}`, then `stewart-evaluate run=<id> suite={GENERALIZATION_SUITE}`"
            )
    return found


def sensor_tables(
    columns: dict[str, tuple[pd.Series, str]], sensors: Sequence[str], family: str = "sine"
) -> dict[str, pd.DataFrame]:
    """Per quantity: rows sensor model, columns estimator (label -> run, estimator), pooled RMSE after the warm-up
    on one family, in table units: a causal filter's start-up, like the LSTM's, is left out."""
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


def plot_against_resolution(
    columns: dict[str, tuple[pd.Series, str]], suite: SuiteSpec, path: Path, family: str = "sine"
) -> None:
    """Velocity and acceleration RMSE after the warm-up on `family` against encoder resolution, one line an
    estimator (label -> run, estimator)."""
    encoders = sorted(
        ((key, s.resolution_um) for key, s in suite.sensors.items() if hasattr(s, "resolution_um")), key=lambda e: e[1]
    )
    fig, axes = plt.subplots(1, 2, figsize=(12, 5.5))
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
    save_figure(fig, path, dpi=100)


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
    save_figure(fig, path, dpi=100)


def sensor_sections(runs: dict[str, pd.Series], suite: SuiteSpec, staging: Path) -> list[str]:
    """The sine family through each sensor model: its tables, CSV and figure written into `staging`, with the
    learned causal filter after NR when the store has its studies; the encoder networks' goals when it has
    sensor-trained models, and the filter's goals G2 and G3 when it has the filter studies."""
    sections = []
    sensors = list(suite.sensors)
    columns = sensor_columns(runs) | learned_filter_column(filter_study_runs())
    by_sensor = sensor_tables(columns, sensors)
    pd.concat(by_sensor, names=["quantity"]).reset_index().to_csv(staging / "generalization_sensors.csv", index=False)
    plot_against_resolution(columns, suite, staging / "generalization_resolution.png")
    sections.append(
        "## Sensors: the sine family read through each sensor model\n\nRMSE after the warm-up (0.25 s pose,"
        " 0.5 s rates), so the start-up of a causal filter is left out as the LSTM's is. The networks see the"
        " sensor's channels (an encoder's rates from its own causal filter); NR tracks the measured lengths,"
        " with exact pose rates from the measured leg rates; NR + filter puts the strongest classical bar"
        f" ({bar_words()}, the best per rate group), tuned on validation trajectories, on NR's poses. The encoder"
        " models were trained through a 10 µm"
        " encoder (conf/sensor/encoder.yaml), the others on exact legs. A hybrid refines its network's pose by"
        " NR; on exact legs its pose rates are the exact ones, through an encoder it keeps the network's rates"
        " (NR's pose rates from the encoder's leg rates are the Newton-Raphson column).\n\n"
        + "\n".join(
            f"### {quantity} RMSE ({unit})\n\n" + markdown(formatted_cells(by_sensor[quantity]))
            for quantity, (_, unit) in QUANTITIES.items()
        )
        + "\n![RMSE against resolution](generalization_resolution.png)\n"
    )
    if any(p in SENSOR_PRESETS for p in runs) and encoder_sensors(suite):
        sections.append(sensor_goal_section(runs, suite))
    return sections + generalization_filter_sections(staging)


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
            f"## {quantity} RMSE ({unit})\n\n" + markdown(formatted_cells(headline[quantity]))
            for quantity, (_, unit) in QUANTITIES.items()
        ]
        sections += [
            f"## {LABELS.get(p, p)}: suite RMSE / its own test-split RMSE\n\n" + markdown(formatted_cells(r, ".2f"))
            for p, r in ratios.items()
        ]
        sections.append(
            "## Trajectory 0 of each family\n\nx and its acceleration, truth and each exact-input model's estimate.\n\n"
            "![traces](generalization_traces.png)\n"
        )
        sections += sensor_sections(runs, suite, staging)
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
        + markdown(formatted_cells(goal, ".1f"))
    )
    return "\n".join(lines) + "\n"
