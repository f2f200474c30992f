"""``nr_filter.md``: the causal filter after NR (docs/evaluation.md, "Where learning pays"), from the nr_filter
studies: RMSE against the window per learner and training process, each configuration's cost beside NR's step,
goal G3 (the pose LSTM against the best windowed filter) and goal G2 (the mixture-trained filter at each encoder
resolution against the strongest bar tuned per family, on the generalization suite)."""

from __future__ import annotations

import math
import tempfile
from collections.abc import Sequence
from pathlib import Path

import matplotlib.pyplot as plt
import mlflow
import numpy as np
import pandas as pd
from omegaconf import OmegaConf

from stewart.config.compose import compose
from stewart.config.schemas import RunSpec
from stewart.core import channels
from stewart.core.atomic import staged
from stewart.core.plots import save_figure
from stewart.core.sensors import HEADLINE_RESOLUTION_UM
from stewart.core.tables import markdown
from stewart.core.trajectories import draw
from stewart.data.samples import samples
from stewart.data.suite import SuiteSpec
from stewart.model.specs import WINDOWED
from stewart.reporting.common import grid_progress, mean_sd, minutes, require, write_markdown
from stewart.reporting.scores import encoder_sensors, suite_score
from stewart.solvers.bar import bar_words
from stewart.solvers.latency import call_latency_us, stepper_latency_us
from stewart.solvers.learned_filter import LearnedFilterFK
from stewart.solvers.newton import NewtonFK
from stewart.tracking.queries import study_runs
from stewart.tracking.spec import LoggerSpec
from stewart.training.evaluate import metric_name
from stewart.training.filter import RATE_GROUPS
from stewart.training.record import stored_run_config

try:  # the onnx extra: without it, a windowed filter's step is timed in numpy, and the table says so
    from stewart.deploy import onnx_filter
except ImportError:
    onnx_filter = None

# The studies (sweeps/<name>.yaml) and what each holds.
STUDIES = {
    "nr_filter": "the window W, the learner and the training process at a 10 µm encoder, 2 seeds",
    "nr_filter_lstm": "the LSTM on NR's pose stream on each training process",
    "nr_filter_resolution": "experiment=nr_filter at each encoder resolution of the generalization suite",
}
PROCESSES = {"nr_filter_sine": "sine", "nr_filter": "mixture"}  # preset -> the training process it names
STUDY_RESOLUTION = HEADLINE_RESOLUTION_UM  # µm: the resolution the window study runs at, and G3's

G3_FACTOR = 1.2  # G3: the pose LSTM within this factor of the best windowed filter's acceleration RMSE

# G2 (raised): NR + the strongest bar / the mixture-trained filter at least (sine, every other family) on each quantity,
# position and attitude alike; the pose is NR's.
G2_GOALS = {
    "velocity": (2.0, 1.0),
    "acceleration": (3.0, 1.5),
    "attitude_rate": (2.0, 1.0),
    "attitude_acceleration": (3.0, 1.5),
}
G2_HOME = "sine"

UNITS = {"velocity": "m/s", "acceleration": "m/s²", "attitude_rate": "rad/s", "attitude_acceleration": "rad/s²"}


def filter_points(runs: pd.DataFrame, study: str) -> pd.DataFrame:
    """One row a run of a filter study: process, learner, window (NaN for the LSTM), resolution, seed, minutes,
    parameters, and each rate group's test RMSE after the warm-up, the filter's and NR + the bar's."""
    metric = "metrics.test/rmse_after_warmup/"
    needed = ["params.model.name", "params.sensor.resolution_um", "params.seed", "metrics.model/parameters"]
    require(runs, [*needed, *(f"{metric}{g}" for g in RATE_GROUPS)], "the nr_filter report")
    rows = []
    for _, run in runs.iterrows():
        window = run.get("params.model.window")
        rows.append(
            {
                "study": study,
                "process": PROCESSES.get(str(run["tags.experiment_preset"]), str(run["tags.experiment_preset"])),
                "learner": str(run["params.model.name"]),
                "window": float(window) if window not in (None, "None") and not pd.isna(window) else math.nan,
                "resolution_um": float(run["params.sensor.resolution_um"]),
                "seed": int(run["params.seed"]),
                "minutes": minutes(run),
                "parameters": int(run["metrics.model/parameters"]),
                "run_id": str(run.run_id),
                **{g: float(run[f"{metric}{g}"]) for g in RATE_GROUPS},
                **{f"bar {g}": float(run[f"metrics.test/bar/rmse_after_warmup/{g}"]) for g in RATE_GROUPS},
            }
        )
    return pd.DataFrame(rows)


CONFIG = ["process", "learner", "window", "resolution_um"]


def config_table(points: pd.DataFrame) -> pd.DataFrame:
    """Per configuration: seeds, mean ± sd of the velocity and acceleration RMSE, NR + the bar's acceleration
    RMSE and its ratio to the filter's (above 1: the filter wins), parameters and minutes a run."""
    once = points.drop_duplicates([*CONFIG, "seed"])  # a configuration and seed in two studies: one run's numbers
    cells = once.groupby(CONFIG, dropna=False, sort=True)
    table = cells.agg(seeds=("seed", "count"), parameters=("parameters", "first"), minutes=("minutes", "mean"))
    for group in ("velocity", "acceleration"):
        table[f"{group} ({UNITS[group]})"] = cells[group].agg(mean_sd)
    table["NR + bar acceleration"] = cells["bar acceleration"].mean().map(lambda v: f"{v:.3g}")
    table["bar / filter, acceleration"] = (cells["bar acceleration"].mean() / cells["acceleration"].mean()).map(
        lambda v: f"{v:.2f}"
    )
    table["minutes"] = table["minutes"].map(lambda m: f"{m:.1f}")
    table = table.reset_index()
    table["window"] = table["window"].map(lambda w: "—" if pd.isna(w) else str(int(w)))
    return table


def conclusion(points: pd.DataFrame) -> str:
    """Plain words from the numbers: per training process at the study's resolution, the configuration with the
    lowest mean acceleration RMSE and how it compares with NR + the bar on its own test split."""
    at = points[points["resolution_um"] == STUDY_RESOLUTION]
    lines = []
    for process, part in at.groupby("process", sort=False):
        means = part.groupby(["learner", "window"], dropna=False)[["acceleration", "velocity"]].mean()
        bars = part.groupby(["learner", "window"], dropna=False)[["bar acceleration", "bar velocity"]].mean()
        best = means["acceleration"].idxmin()
        accel = bars.loc[best, "bar acceleration"] / means.loc[best, "acceleration"]
        velocity = bars.loc[best, "bar velocity"] / means.loc[best, "velocity"]
        name = best[0] if pd.isna(best[1]) else f"{best[0]}, W = {int(best[1])}"
        verdict = "the learned filter pays" if accel > 1 and velocity > 1 else "it does not beat NR + the bar on both"
        lines.append(
            f"- trained and tested on {process}: the best is {name}, {accel:.2f}x better than NR + the strongest bar on"
            f" acceleration and {velocity:.2f}x on velocity (above 1: better); {verdict} here."
        )
    return "**Conclusion, in distribution.**\n\n" + "\n".join(lines) + "\n\n" + preset_check(points)


def preset_check(points: pd.DataFrame) -> str:
    """Whether `experiment=nr_filter` (conf/experiment/nr_filter.yaml) trains the window study's best windowed
    configuration on the mixture, the one the resolution study and G2 should use."""
    model = compose(["experiment=nr_filter"]).model
    chosen = f"{model.name}, W = {model.window}"
    study = points[(points["study"] == "nr_filter") & (points["process"] == PROCESSES["nr_filter"])]
    study = study[study["resolution_um"] == STUDY_RESOLUTION].dropna(subset=["window"])
    if study.empty:
        return f"`experiment=nr_filter` trains {chosen}; the window study has no mixture run to check it against.\n"
    learner, window = study.groupby(["learner", "window"])["acceleration"].mean().idxmin()
    verdict = (
        "the study's best"
        if (learner, int(window)) == (model.name, model.window)
        else f"not the study's best ({learner}, W = {int(window)}): set it in conf/experiment/nr_filter.yaml and"
        " rerun the resolution study"
    )
    return f"`experiment=nr_filter` trains {chosen}: {verdict}.\n"


def plot_against_window(points: pd.DataFrame, path: Path) -> None:
    """Acceleration RMSE against W for each windowed learner, a panel a training process, at the study's
    resolution; NR + the bar and the pose LSTM as lines."""
    points = points[points["resolution_um"] == STUDY_RESOLUTION]
    processes = list(dict.fromkeys(points["process"]))
    fig, axes = plt.subplots(1, len(processes), figsize=(6 * len(processes), 4.2), squeeze=False)
    for ax, process in zip(axes[0], processes, strict=True):
        mine = points[points["process"] == process]
        for learner in WINDOWED:
            part = mine[mine["learner"] == learner].groupby("window")["acceleration"].agg(["mean", "std"])
            if not part.empty:
                ax.errorbar(part.index, part["mean"], yerr=part["std"].fillna(0), marker="o", capsize=3, label=learner)
        ax.axhline(mine["bar acceleration"].mean(), color="grey", linestyle="--", label="NR + the strongest bar")
        lstm = mine[mine["learner"] == "pose_lstm"]["acceleration"]
        if not lstm.empty:
            ax.axhline(lstm.mean(), color="tab:red", linestyle=":", label="pose LSTM (no window)")
        ax.set(xscale="log", yscale="log", xlabel="window W (samples)", ylabel="test acceleration RMSE (m/s²)")
        ax.set_title(f"trained and tested on {process}, {STUDY_RESOLUTION:g} µm")
        ax.grid(True, which="both", alpha=0.3)
        ax.legend(fontsize=8)
    fig.tight_layout()
    save_figure(fig, path, dpi=100)


def step_costs(run_ids: dict[str, str], logger: LoggerSpec) -> pd.DataFrame:
    """Per labelled filter run: its filter's step (onnxruntime for a windowed filter with the onnx extra, else its
    own stepper) and NR's step, median and p99 µs, each pair measured one after the other now, on NR's poses of
    trajectory 0 of the first run's process."""
    spec = RunSpec.from_config(stored_run_config(logger, next(iter(run_ids.values()))))
    params = draw(spec.platform, spec.trajectory, spec.data.n_steps, spec.data.dt, spec.seed, np.arange(1)).parameters
    inputs, truth = (x[0] for x in samples(spec.platform, spec.trajectory, params, spec.data.n_steps, spec.data.dt))
    start = truth[0, channels.POSE]
    poses = NewtonFK(spec.platform, initial_pose=start).poses(inputs[None, :, channels.POSE])[0]
    rows = []
    with tempfile.TemporaryDirectory() as folder:
        for k, (label, run_id) in enumerate(run_ids.items()):
            fk = LearnedFilterFK.load(run_id, logger)
            newton = stepper_latency_us(NewtonFK(spec.platform, initial_pose=start).stream(), inputs)
            if onnx_filter is not None and fk.filter.window is not None:
                onnx_filter.export_filter_onnx(fk.filter, Path(folder) / str(k), run_id)
                how, step = "onnxruntime", onnx_filter.OnnxFilterStepper(Path(folder) / str(k)).step
            else:
                how, step = "its own stepper (numpy or eager torch)", fk.filter.stepper().push
            median, p99 = call_latency_us(step, list(poses))
            rows.append(
                {
                    "configuration": label,
                    "filter step": how,
                    "median step (µs)": f"{median:.1f}",
                    "p99 step (µs)": f"{p99:.1f}",
                    "NR step (µs)": f"{newton[0]:.1f}",
                    "filter / NR": f"{median / newton[0]:.2f}",
                }
            )
    return pd.DataFrame(rows)


def cost_goal(points: pd.DataFrame, costs: pd.DataFrame) -> str:
    """The cost goal: the chosen filter's step (experiment=nr_filter at the study's resolution, from
    nr_filter_resolution) no dearer than NR's, as the cost table measured them side by side."""
    chosen = points[(points["study"] == "nr_filter_resolution") & (points["resolution_um"] == STUDY_RESOLUTION)]
    if chosen.empty:
        return "The cost goal needs the nr_filter_resolution study: its 10 µm run is the chosen filter.\n"
    row = costs.set_index("configuration").loc[label(chosen.iloc[0])]
    verdict = "met" if float(row["filter / NR"]) <= 1.0 else "NOT met"
    return (
        f"Cost goal, the chosen filter ({label(chosen.iloc[0])}, {row['filter step']}) no dearer a step than NR:"
        f" {row['median step (µs)']} µs against {row['NR step (µs)']} µs; {verdict}.\n"
    )


def label(row: pd.Series) -> str:
    """A configuration's name: learner, window, process, resolution."""
    window = "" if pd.isna(row["window"]) else f", W = {int(row['window'])}"
    return f"{row['learner']}{window}, {row['process']}, {row['resolution_um']:g} µm"


def g3_text(points: pd.DataFrame) -> str:
    """G3 per training process at the study's resolution: the pose LSTM's mean acceleration RMSE over the best
    windowed configuration's, and whether it is within G3_FACTOR."""
    at = points[points["resolution_um"] == STUDY_RESOLUTION]
    lines = []
    for process, part in at.groupby("process", sort=False):
        means = part.groupby(["learner", "window"], dropna=False)["acceleration"].mean()
        windowed = means[means.index.get_level_values("learner").isin(WINDOWED)]
        if "pose_lstm" not in means.index.get_level_values("learner") or windowed.empty:
            continue
        (learner, window), best = windowed.idxmin(), windowed.min()
        ratio = means.xs("pose_lstm", level="learner").iloc[0] / best
        verdict = "met" if ratio <= G3_FACTOR else "NOT met"
        lines.append(
            f"- trained and tested on {process}: the pose LSTM's acceleration RMSE is {ratio:.2f}x that of the best"
            f" windowed filter ({learner}, W = {int(window)}); within {G3_FACTOR:g}x: {verdict}."
        )
    if not lines:
        return "G3 needs the nr_filter and nr_filter_lstm studies at 10 µm: run both sweeps.\n"
    return "\n".join(lines) + "\n"


def ratio(run: pd.Series, estimator: str, family: str, group: str, sensor: str) -> float:
    """NR + the bar's pooled RMSE after the warm-up over `estimator`'s, on one family and sensor of the suite."""

    def pooled(name: str) -> float:
        scores = [suite_score(run, name, family, c, sensor, "rmse_after_warmup") for c in RATE_GROUPS[group]]
        return math.sqrt(np.mean(np.square(scores)))

    return pooled("newton_raphson_filter") / pooled(estimator)


def g2_table(runs: pd.DataFrame, families: Sequence[str], sensors: Sequence[tuple[str, float]]) -> pd.DataFrame:
    """G2 per resolution and quantity: on each of the suite's `families`, NR + the bar / the filter (the run
    trained at that resolution, scored through the suite's encoder of it; `sensors` are (key, µm)), the goal met
    or not, and the oracle (an FIR fitted per family) beside it."""
    by_resolution = {float(run["params.sensor.resolution_um"]): run for _, run in runs.iterrows()}
    rows = []
    for sensor, resolution in sensors:
        if resolution not in by_resolution:
            continue
        run = by_resolution[resolution]
        for group, (home_goal, other_goal) in G2_GOALS.items():
            row: dict[str, object] = {"resolution_um": resolution, "quantity": group}
            met = True
            for family in families:
                goal = home_goal if family == G2_HOME else other_goal
                learned = ratio(run, "newton_raphson_learned_filter", family, group, sensor)
                oracle = ratio(run, "newton_raphson_fir_oracle", family, group, sensor)
                met &= learned >= goal
                row[family] = f"{learned:.2f} (≥ {goal:g}; oracle {oracle:.2f})"
            row["G2"] = "met" if met else "NOT met"
            rows.append(row)
    return pd.DataFrame(rows)


def g2_section(runs: pd.DataFrame) -> str:
    """G2 from the nr_filter_resolution runs that carry generalization-suite scores; what to run if none do."""
    scores = [c for c in runs.columns if c.startswith("metrics.suite_newton_raphson_learned_filter/")]
    scored = runs[runs[scores].notna().any(axis=1)] if scores else runs.iloc[:0]
    if scored.empty:
        return (
            "G2 needs the nr_filter_resolution runs scored on the suite: `stewart-evaluate run=<run id>"
            " suite=generalization` for each.\n"
        )
    suites = [  # each run scored through its own encoder at least: the sensors are theirs together
        SuiteSpec.from_config(
            OmegaConf.create(mlflow.artifacts.load_text(f"runs:/{run_id}/suite/generalization/suite.yaml"))
        )
        for run_id in scored.run_id
    ]
    sensors = sorted({entry for suite in suites for entry in encoder_sensors(suite)}, key=lambda entry: entry[1])
    table = g2_table(scored, list(suites[0].families), sensors)
    verdict = "met" if (table["G2"] == "met").all() else "NOT met"
    return (
        "G2, raised: at each encoder resolution, experiment=nr_filter trained at it, against NR + the strongest bar"
        " tuned per (family, sensor) on the generalization suite (RMSE after the 0.5 s warm-up, pooled over x, y, z or"
        f" roll, pitch, yaw; above 1 the filter wins). Goals: acceleration ≥ 3 on {G2_HOME}, ≥ 1.5 elsewhere; velocity"
        f" ≥ 2 on {G2_HOME}, ≥ 1 elsewhere; the attitude's alike. The oracle is an FIR of the run's window fitted"
        " on 100 trajectories of each family itself: it knows the family, as the tuned bar does. The pose is NR's.\n\n"
        + markdown(table)
        + f"\nG2 is {verdict}.\n"
    )


def filter_study_runs() -> dict[str, pd.DataFrame]:
    """The finished runs of each filter study that has any, by study."""
    found = {study: study_runs(study) for study in STUDIES}
    return {study: frame for study, frame in found.items() if not frame.empty}


def goal_sections(found: dict[str, pd.DataFrame], points: pd.DataFrame) -> list[str]:
    """Goals G3 and G2 of the filter studies' runs `found` and their `points`."""
    return [
        "## Goal G3: the recurrent answer\n\n" + g3_text(points),
        "## Goal G2: the mixture-trained filter at every resolution\n\n"
        + g2_section(found.get("nr_filter_resolution", pd.DataFrame(columns=["run_id"]))),
    ]


def learned_filter_column(found: dict[str, pd.DataFrame]) -> dict[str, tuple[pd.Series, str]]:
    """The sensor tables' column of the learned filter: the suite-scored experiment=nr_filter run at the study's
    resolution (its filter applied through every sensor of the suite), if there is one."""
    runs = found.get("nr_filter_resolution", pd.DataFrame())
    marker = f"metrics.{metric_name('newton_raphson_learned_filter', 'sine', 'encoder_10um', 'rmse', 'vx')}"
    if runs.empty or marker not in runs:
        return {}
    scored = runs[runs[marker].notna() & (runs["params.sensor.resolution_um"].astype(float) == STUDY_RESOLUTION)]
    if scored.empty:
        return {}
    label = f"NR + learned filter (experiment=nr_filter, {STUDY_RESOLUTION:g} µm)"
    return {label: (scored.iloc[-1], "newton_raphson_learned_filter")}


def generalization_filter_sections(staging: Path) -> list[str]:
    """The generalization report's part of the filter studies: the window figure and goals G2 and G3 (none
    without the window study)."""
    found = filter_study_runs()
    if "nr_filter" not in found:
        return []
    points = pd.concat([filter_points(frame, study) for study, frame in found.items()], ignore_index=True)
    plot_against_window(points, staging / "nr_filter_window.png")
    figure = (
        "## The learned causal filter after NR\n\nFrom the nr_filter studies (reports/nr_filter.md has their"
        " tables and costs): test acceleration RMSE against the window, per learner and training process.\n\n"
        "![window](nr_filter_window.png)\n"
    )
    return [figure, *goal_sections(found, points)]


def nr_filter_sections(logger: LoggerSpec, staging: Path) -> tuple[list[str], pd.DataFrame]:
    """The report's sections and figure (into `staging`), and every study run read; LookupError without the
    window study."""
    found = filter_study_runs()
    if "nr_filter" not in found:
        raise LookupError(
            f"no finished runs of study nr_filter in {mlflow.get_tracking_uri()}: run"
            " `stewart-sweep sweeps/nr_filter.yaml` first"
        )
    points = pd.concat([filter_points(frame, study) for study, frame in found.items()], ignore_index=True)
    points.to_csv(staging / "nr_filter.csv", index=False, float_format="%.6g")
    plot_against_window(points, staging / "nr_filter_window.png")
    table = config_table(points)
    firsts = points.sort_values("seed").drop_duplicates(CONFIG)
    costs = step_costs({label(row): row["run_id"] for _, row in firsts.iterrows()}, logger)
    progress = " ".join(f"`{s}`: {grid_progress(s, frame)}" for s, frame in found.items())
    sections = [
        "## The study\n\n"
        + "".join(f"- `stewart-sweep sweeps/{s}.yaml`: {STUDIES[s]}.\n" for s in found)
        + f"\n{progress}\n\nTest split of each run's own process, through its sensor; RMSE after the 0.5 s"
        f" warm-up, pooled over x, y and z, mean ± sd over seeds; NR + the strongest classical bar ({bar_words()},"
        " the best per rate group, `stewart/solvers/bar.py`) tuned on the validation split;"
        " its SG for acceleration is the fallback before a windowed filter's warm-up ladder.\n\n"
        + markdown(table)
        + "\n"
        + conclusion(points),
        "## Acceleration against the window\n\n![window](nr_filter_window.png)\n",
        "## Cost\n\nOne step of each configuration's filter (its first seed's run) and NR's step, the two measured"
        " one after the other when this report was written, over NR's poses of trajectory 0 of the first run's"
        " process.\n\n" + markdown(costs) + "\n" + cost_goal(points, costs),
        *goal_sections(found, points),
    ]
    return sections, pd.concat(found.values())


def build_nr_filter_report(out: Path, logger: LoggerSpec) -> Path:
    """Write nr_filter.md, nr_filter.csv and its figure into `out`; returns the Markdown path."""
    with staged(out) as staging:
        sections, runs = nr_filter_sections(logger, staging)
        commits = sorted({str(c) for c in runs["tags.git_commit"]})
        write_markdown(
            staging / "nr_filter.md",
            "Where learning pays: a learned causal filter after Newton-Raphson, from MLflow",
            sections,
            runs,
            trained_at_commits=", ".join(commits),
            tracking_uri=mlflow.get_tracking_uri(),
        )
    return out / "nr_filter.md"
