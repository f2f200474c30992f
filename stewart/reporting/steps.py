"""The steps of ``make reports`` (:mod:`stewart.reporting.pipeline` runs them): each report's studies, runs and
suite scores, then the reports and benchmarks, each step the project's own command as a user would run it, built
against the pipeline's one store (:class:`Store`) at its scale (:class:`Context`).

At ``smoke`` scale the same steps run with tiny data, a few optimiser steps and one trial of each study
(:data:`SMOKE_TRAINING`, :data:`SMOKE_TRIALS`), in a few minutes: CI runs it, so the pipeline cannot rot.
"""

from __future__ import annotations

import functools
import sys
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Literal

import mlflow

from stewart.config.compose import compose
from stewart.core.paths import PROJECT_ROOT
from stewart.data.suite import SuiteSpec
from stewart.deploy.shipped import ESTIMATORS
from stewart.reporting.nr_filter import STUDY_RESOLUTION
from stewart.reporting.scores import GENERALIZATION_PRESETS, SENSOR_PRESETS, encoder_sensors
from stewart.tracking.queries import latest_preset_run, resumable_preset_run, study_runs

Scale = Literal["full", "smoke"]
SCALES: tuple[Scale, ...] = ("full", "smoke")
SUITE = "generalization"  # the suite every scored model runs on (conf/suite/)

# What smoke scale adds to every training and trial: 20 trajectories, three optimiser steps validated after
# each (a preset's own window, up to 501 steps, still fits the 1000-step trajectories).
SMOKE_TRAINING = (
    "data.n_trajectories=20",
    "trainer.max_epochs=1",
    "trainer.max_steps=3",
    "trainer.val_every_n_steps=1",
    "trainer.progress_bar=false",
)
# Trials a study runs at smoke scale: one, or as many as its report needs to compare (both models of a data
# scale study, which its grid gives first at its smallest size).
SMOKE_TRIALS = {"data_scale": 3, "data_scale_encoder": 3}
SMOKE_SUITE_TRAJECTORIES = 2  # a family of the suite
# What a study needs beyond SMOKE_TRAINING at smoke scale: the rate estimator trains on each of seven families, its
# correction for as few steps as the gate, and it is scored on the suites' smoke size.
SMOKE_RATE_GATE = (
    "data.n_trajectories=60",
    "model.correction_steps=3",
    f"eval.suite_trajectories={SMOKE_SUITE_TRAJECTORIES}",
)
SMOKE_DATA = dict.fromkeys(("rate_gate", "rate_gate_curve", "rate_gate_gru", "rate_gate_gru_fixed"), SMOKE_RATE_GATE)
SMOKE_CLASSICAL_STEPS = ("3", "30")  # µm: the classical fallback's steps at smoke scale
SMOKE_BENCHMARKS = {
    "kinematics": ("--steps", "50", "--batch", "1000", "--repeats", "1"),
    "data": ("data=smoke",),
    "filters": ("--resolutions", "10"),
    "guard": ("--trajectories", "1"),
}


@dataclass(frozen=True)
class Store:
    """The one folder a pipeline writes into: MLflow's sqlite store and artifacts, the Optuna studies, the data
    cache, each step's log and the pipeline's own record."""

    folder: Path

    @property
    def tracking_uri(self) -> str:
        return f"sqlite:///{self.folder.resolve() / 'mlflow.db'}"

    @property
    def optuna_url(self) -> str:
        return f"sqlite:///{self.folder.resolve() / 'optuna.db'}"

    @property
    def training_overrides(self) -> tuple[str, ...]:
        """Hydra overrides that put a training's run, artifacts and data cache into the store."""
        root = self.folder.resolve()
        return (
            f"logger.tracking_uri={self.tracking_uri}",
            f"logger.artifact_location={root / 'artifacts'}",
            f"data.cache_dir={root / 'cache'}",
        )

    @property
    def record(self) -> Path:
        return self.folder / "pipeline.json"

    def log(self, step: str) -> Path:
        return self.folder / "logs" / f"{step}.log"


@dataclass(frozen=True)
class Context:
    """What a step's commands are built from: the store, the scale, the folder the reports go to, and the
    workers each sweep step runs (``stewart-sweep --workers``: the cores split among them)."""

    store: Store
    scale: Scale
    out: Path
    workers: int = 1

    @property
    def smoke(self) -> bool:
        return self.scale == "smoke"


Commands = Callable[[Context], list[list[str]]]


@dataclass(frozen=True)
class Step:
    """One step: its name, what it is, and its commands (each a ``python -m`` argv), built when the step starts,
    so that they can name the runs earlier steps made. Its estimated minutes are those it last took at full scale
    (:func:`measured_minutes`)."""

    name: str
    kind: str
    commands: Commands = field(repr=False)
    smoke: bool = True  # whether smoke scale runs it too (CI's minutes are few)


def _module(command: str) -> list[str]:
    return [sys.executable, "-m", f"stewart.commands.{command}"]


def train(preset: str) -> Step:
    """``stewart-train experiment=<preset>``, or ``resume=<run>`` of an earlier attempt that did not finish."""

    def commands(ctx: Context) -> list[list[str]]:
        mlflow.set_tracking_uri(ctx.store.tracking_uri)
        unfinished = resumable_preset_run(preset)
        if unfinished is not None:
            return [[*_module("train"), f"resume={unfinished}", *ctx.store.training_overrides[:1]]]
        smoke = SMOKE_TRAINING if ctx.smoke else ()
        return [[*_module("train"), f"experiment={preset}", *ctx.store.training_overrides, *smoke]]

    return Step(preset, "train", commands)


def sweep(study: str, smoke: bool = True) -> Step:
    """``stewart-sweep sweeps/<study>.yaml``: a rerun resumes the study where it stopped; `smoke`: at smoke scale
    too."""

    def commands(ctx: Context) -> list[list[str]]:
        trials = ["--trials", str(SMOKE_TRIALS.get(study, 1))]
        smoke = [*trials, *SMOKE_TRAINING, *SMOKE_DATA.get(study, ())] if ctx.smoke else []
        path = PROJECT_ROOT / "sweeps" / f"{study}.yaml"
        storage = ["--storage", ctx.store.optuna_url, "--workers", str(ctx.workers)]
        return [[*_module("sweep"), str(path), *storage, *ctx.store.training_overrides, *smoke]]

    return Step(study, "sweep", commands, smoke)


@functools.cache
def the_suite() -> SuiteSpec:
    """The suite every scored model runs on, as conf/suite/ composes it."""
    return SuiteSpec.from_config(compose([f"suite={SUITE}", "run=none"], "evaluate").suite)


def suite_overrides(ctx: Context, sensors: Sequence[str] = ()) -> list[str]:
    """Overrides of ``stewart-evaluate suite=…``: the store, at smoke scale a few trajectories of each part of a
    family, and with `sensors` every other sensor model of the suite left out."""
    suite = the_suite()
    found = [f"suite={SUITE}", f"logger.tracking_uri={ctx.store.tracking_uri}"]
    if ctx.smoke:
        found += [f"suite.families.{f}.trajectories={SMOKE_SUITE_TRAJECTORIES}" for f in suite.families]
        found += [f"suite.{part}_trajectories={SMOKE_SUITE_TRAJECTORIES}" for part in ("validation", "oracle")]
    return found + [f"~suite.sensors.{key}" for key in suite.sensors if sensors and key not in sensors]


def score_presets(ctx: Context) -> list[list[str]]:
    """Each model preset of the generalization report, its latest run scored on the suite."""
    mlflow.set_tracking_uri(ctx.store.tracking_uri)
    found = []
    for preset in (*GENERALIZATION_PRESETS, *SENSOR_PRESETS):
        run = latest_preset_run(preset)
        if run is None:
            raise LookupError(f"no finished experiment={preset} run in {ctx.store.tracking_uri} to score")
        found.append([*_module("evaluate"), f"run={run.run_id}", *suite_overrides(ctx)])
    return found


def score_filters(ctx: Context) -> list[list[str]]:
    """Each nr_filter_resolution run on the suite through its own encoder; the study's resolution on every
    sensor model too (the generalization report's learned-filter column)."""
    mlflow.set_tracking_uri(ctx.store.tracking_uri)
    suite = the_suite()
    by_resolution = {um: key for key, um in encoder_sensors(suite)}
    found = []
    for _, run in study_runs("nr_filter_resolution").iterrows():
        resolution = float(run["params.sensor.resolution_um"])
        sensors = () if resolution == STUDY_RESOLUTION else (by_resolution[resolution],)
        found.append([*_module("evaluate"), f"run={run.run_id}", *suite_overrides(ctx, sensors)])
    return found


def report(name: str, *extra: str) -> Step:
    """``stewart-report <name> [extra …]`` into the reports folder."""

    def commands(ctx: Context) -> list[list[str]]:
        return [[*_module("report"), name, *extra, "--out", str(ctx.out), "--tracking-uri", ctx.store.tracking_uri]]

    return Step(f"report {name}", "report", commands)


def estimators_folder(ctx: Context) -> Path:
    """Where shipping writes: into the package when the reports go to reports/, else beside the reports."""
    return ESTIMATORS if ctx.out.resolve() == (PROJECT_ROOT / "reports").resolve() else ctx.out / "estimators"


def ship_estimators(ctx: Context) -> list[list[str]]:
    """``stewart-ship``: the rate_gate study's estimators into :func:`estimators_folder`."""
    return [[*_module("ship"), "--out", str(estimators_folder(ctx)), "--tracking-uri", ctx.store.tracking_uri]]


def ship_classical(ctx: Context) -> list[list[str]]:
    """``stewart-ship --classical``: the classical fallback's table into :func:`estimators_folder`; at smoke scale
    SMOKE_CLASSICAL_STEPS alone, on a few trajectories of each family."""
    smoke = ["--trajectories", str(SMOKE_SUITE_TRAJECTORIES), "--steps", *SMOKE_CLASSICAL_STEPS] if ctx.smoke else []
    return [[*_module("ship"), "--classical", "--out", str(estimators_folder(ctx)), *smoke]]


def benchmark(suite: str) -> Step:
    """``stewart-benchmark <suite> --out <reports>/<suite>.md``."""

    def commands(ctx: Context) -> list[list[str]]:
        options = list(SMOKE_BENCHMARKS.get(suite, ())) if ctx.smoke else []
        if suite == "realtime":
            mlflow.set_tracking_uri(ctx.store.tracking_uri)
            runs = study_runs("nr_filter_resolution")  # empty in a store that holds none of its runs
            chosen = runs[runs["params.sensor.resolution_um"].astype(float) == STUDY_RESOLUTION] if len(runs) else runs
            options += ["--filter", str(chosen.run_id.iloc[0])] if not chosen.empty else []
            options += [f"logger.tracking_uri={ctx.store.tracking_uri}"]
        if suite == "guard":  # the estimators the pipeline shipped, its smoke ones at smoke scale
            options += ["--estimators", str(estimators_folder(ctx))]
        return [[*_module("benchmark"), suite, "--out", str(ctx.out / f"{suite}.md"), *options]]

    return Step(f"benchmark {suite}", "benchmark", commands)


# The steps in order; their minutes at full scale: reports/minutes.json (:func:`measured_minutes`).
STEPS: tuple[Step, ...] = (
    sweep("ablation_arch"),
    sweep("ablation_loss"),
    report("ablations"),
    train("best"),
    sweep("best_lstm_search"),
    train("best_lstm"),
    sweep("best_ablation"),
    report("best", "--register-champion"),  # the champion stewart-fk run=models:/stewart-fk@champion loads
    train("paper"),
    train("mixture"),
    train("encoder_mlp"),
    train("encoder_lstm"),
    train("encoder_lstm_lengths"),
    sweep("nr_filter"),
    sweep("nr_filter_lstm"),
    sweep("nr_filter_resolution"),
    Step("score presets", "evaluate", score_presets),
    Step("score filters", "evaluate", score_filters),
    report("generalization"),
    report("nr-filter"),
    sweep("data_scale"),
    sweep("data_scale_encoder"),
    report("data-scale"),
    benchmark("kinematics"),
    benchmark("data"),
    benchmark("filters"),
    Step("ship classical fallback", "ship", ship_classical),
    sweep("rate_gate"),
    sweep("rate_gate_curve"),  # at smoke scale its smallest point alone (the grid's first)
    report("rate-gate-curve"),  # its own report: rebuilt from its study and rate_gate's alone
    sweep("rate_gate_gru"),
    sweep("rate_gate_gru_fixed"),
    sweep("rate_gate_seeds", smoke=False),
    sweep("rate_gate_gru_seeds", smoke=False),
    Step("ship rate estimators", "ship", ship_estimators),
    benchmark("guard"),
    report("rate-gate"),
    benchmark("realtime"),
)


def chosen_steps(names: Sequence[str]) -> tuple[Step, ...]:
    """The steps named, in the pipeline's order (all of them if `names` is empty); ValueError naming any name that
    is no step."""
    unknown = sorted(set(names) - {step.name for step in STEPS})
    if unknown:
        raise ValueError(f"no step named {', '.join(map(repr, unknown))} (stewart-reports --list names the steps)")
    return tuple(step for step in STEPS if not names or step.name in names)
