"""``make reports``: every committed report rebuilt from nothing, into one store, from one commit.

The pipeline is the project's own commands in order (:data:`STEPS`): the studies and runs each report reads,
the suite scores, then the reports and benchmarks. Each step is run as a user would run it, in a subprocess
with the store's MLflow and Optuna URLs, its output kept in ``<store>/logs/<step>.log``. Finished steps are
written to ``<store>/pipeline.json`` as they end, so a rerun skips them; an interrupted sweep resumes through
its Optuna study and an interrupted training through ``resume=<run>``. A step that fails stops the pipeline
with its one-line error; what finished stays.

At ``smoke`` scale the same steps run with tiny data, a few optimiser steps and one trial of each study
(:data:`SMOKE_TRAINING`, :data:`SMOKE_TRIALS`), in a few minutes: CI runs it, so the pipeline cannot rot.
Its reports go into the store's folder, never over the committed ones.
"""

from __future__ import annotations

import datetime as dt
import functools
import json
import os
import subprocess
import sys
import threading
import time
from collections.abc import Callable, Iterator, Sequence
from contextlib import contextmanager
from dataclasses import dataclass, field
from pathlib import Path
from typing import Literal, TextIO

import mlflow
from filelock import FileLock, Timeout

from stewart.config.compose import compose
from stewart.core.atomic import write_text
from stewart.core.paths import PROJECT_ROOT
from stewart.core.provenance import git_state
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
SMOKE_BENCHMARKS = {
    "kinematics": ("--steps", "50", "--batch", "1000", "--repeats", "1"),
    "data": ("data=smoke",),
    "filters": ("--resolutions", "10"),
}
MINUTES_FILE = "minutes.json"  # each step's measured minutes, beside the reports
TALLY_S = 60.0  # s; how often a running step's minutes go into the record: an interruption loses at most this
STOP_GRACE_S = 120.0  # s; how long a stopped pipeline waits for its step's command to end its run (a training step)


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


def ship_estimators(ctx: Context) -> list[list[str]]:
    """``stewart-ship``: the rate_gate study's estimators into the package when the reports go to reports/, else
    beside the reports."""
    into = ESTIMATORS if ctx.out.resolve() == (PROJECT_ROOT / "reports").resolve() else ctx.out / "estimators"
    return [[*_module("ship"), "--out", str(into), "--tracking-uri", ctx.store.tracking_uri]]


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
    sweep("rate_gate"),
    sweep("rate_gate_curve"),  # at smoke scale its smallest point alone (the grid's first)
    report("rate-gate-curve"),  # its own report: rebuilt from its study and rate_gate's alone
    sweep("rate_gate_gru"),
    sweep("rate_gate_gru_fixed"),
    sweep("rate_gate_seeds", smoke=False),
    sweep("rate_gate_gru_seeds", smoke=False),
    Step("ship rate estimators", "ship", ship_estimators),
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


class StepFailed(RuntimeError):
    """A step's command exited non-zero; the message is its one line."""


def run_pipeline(ctx: Context, steps: Sequence[Step] = STEPS, echo: Callable[[str], None] = print) -> dict[str, float]:
    """Run every step not yet finished in `ctx`'s store, in order: a line as each starts (when, and the log that
    shows its progress) and one as it ends, one line for a step done before or skipped; the minutes of each step
    this call finished, its interrupted attempts' minutes included. StepFailed (the pipeline's record keeps
    what finished, and the minutes of what did not) at the first that fails."""
    ctx.store.folder.mkdir(parents=True, exist_ok=True)
    with _only_pipeline(ctx.store):
        record = _open_record(ctx)
        took: dict[str, float] = {}
        width = max(len(step.name) for step in steps)
        for k, step in enumerate(steps, 1):
            head = f"[{k:2d}/{len(steps)}] {step.name:<{width}}  {step.kind:<9}  estimated {_estimate(step, ctx)}"
            if step.name in record["steps"]:
                echo(f"{head}  done before: {record['steps'][step.name]['minutes']:.1f} min")
                continue
            if ctx.smoke and not step.smoke:
                echo(f"{head}  skipped at smoke scale")
                continue
            before = record["unfinished"].get(step.name, 0.0)  # the minutes of its attempts that were interrupted
            echo(f"{head}  started {_now()}; its output: {ctx.store.log(step.name)}")  # a step may take an hour
            try:
                with _tally(ctx.store.record, record, step.name) as so_far:
                    _run(step, ctx)
            except StepFailed as failed:
                echo(f"{head}  FAILED after {so_far() - before:.1f} min")
                raise StepFailed(f"step {step.name!r} failed: {failed} (log: {ctx.store.log(step.name)})") from None
            took[step.name] = record["unfinished"].pop(step.name)
            record["steps"][step.name] = {"minutes": round(took[step.name], 2), "finished": _now()}
            write_text(ctx.store.record, json.dumps(record, indent=2))
            if not ctx.smoke:
                record_minutes(
                    ctx.out, step.name, took[step.name], record["commit"], record["steps"][step.name]["finished"]
                )
            earlier = f" ({before:.1f} of them in attempts interrupted before)" if before else ""
            echo(f"{head}  took {took[step.name]:.1f} min{earlier}")
        return took


@contextmanager
def _tally(path: Path, record: dict, step: str) -> Iterator[Callable[[], float]]:
    """Keep ``record["unfinished"][step]``, the step's minutes over all its attempts, in the record at `path`
    every TALLY_S while the step runs, and once more as it ends however it ends; yields the minutes so far."""
    before, start, stop = record["unfinished"].get(step, 0.0), time.monotonic(), threading.Event()

    def so_far() -> float:
        return before + (time.monotonic() - start) / 60

    def write() -> None:
        record["unfinished"][step] = round(so_far(), 2)
        write_text(path, json.dumps(record, indent=2))

    def beat() -> None:
        while not stop.wait(TALLY_S):
            write()

    thread = threading.Thread(target=beat, daemon=True)
    thread.start()
    try:
        yield so_far
    finally:
        stop.set()
        thread.join()
        write()


def _estimate(step: Step, ctx: Context) -> str:
    if ctx.smoke:
        return "<1 min"
    measured = measured_minutes(ctx.out).get(step.name)
    return "not measured yet" if measured is None else f"{measured['minutes']:g} min"


def minutes_file(out: Path) -> Path:
    """Where a full-scale pipeline keeps each finished step's minutes, beside the reports it writes (committed
    with them in reports/)."""
    return out / MINUTES_FILE


def measured_minutes(out: Path) -> dict[str, dict]:
    """Each step's last full-scale wall minutes, all its attempts counted, with the commit and time it finished
    at (:func:`minutes_file`); empty where the pipeline has not run at full scale into `out`."""
    path = minutes_file(out)
    return json.loads(path.read_text()) if path.exists() else {}


def record_minutes(out: Path, step: str, minutes: float, commit: str, finished: str) -> None:
    """Keep `step`'s `minutes` (finished at commit `commit`, time `finished`) in `out`'s minutes file."""
    found = measured_minutes(out) | {step: {"minutes": round(minutes, 2), "commit": commit, "finished": finished}}
    out.mkdir(parents=True, exist_ok=True)
    write_text(minutes_file(out), json.dumps(found, indent=2, sort_keys=True) + "\n")


def _run(step: Step, ctx: Context) -> None:
    """Each of the step's commands in turn, output to its log; StepFailed with the last line it wrote to
    stderr if one exits non-zero."""
    log = ctx.store.log(step.name)
    log.parent.mkdir(parents=True, exist_ok=True)
    env = os.environ | {"MLFLOW_TRACKING_URI": ctx.store.tracking_uri, "PYTHONUNBUFFERED": "1"}
    with log.open("a") as sink:
        try:
            commands = step.commands(ctx)
        except LookupError as error:
            raise StepFailed(" ".join(str(error).split())) from None
        for argv in commands:
            sink.write(f"$ {' '.join(argv)}\n")
            sink.flush()
            process = subprocess.Popen(argv, stdout=sink, stderr=subprocess.PIPE, text=True, env=env, cwd=PROJECT_ROOT)
            try:
                _, stderr = process.communicate()
            except KeyboardInterrupt:
                _let_it_end(process, sink)
                raise
            sink.write(stderr)
            if process.returncode != 0:
                lines = [line for line in stderr.splitlines() if line.strip()]
                raise StepFailed(lines[-1] if lines else f"exit status {process.returncode}")


def _let_it_end(process: subprocess.Popen, sink: TextIO) -> None:
    """The pipeline was stopped with Ctrl-C. Its step's command, in the same process group, had the Ctrl-C too and
    ends as a command does (a training after its current step, its run KILLED and resumable): wait for that, its
    last words into the log, for at most STOP_GRACE_S; then, or at a second Ctrl-C, kill it."""
    try:
        _, rest = process.communicate(timeout=STOP_GRACE_S)
    except (subprocess.TimeoutExpired, KeyboardInterrupt):
        process.kill()
        _, rest = process.communicate()
    sink.write(rest or "")


def _open_record(ctx: Context) -> dict:
    """The store's record of finished steps, or a new one; ValueError if the store was started at another
    commit or scale, or (at full scale) the working tree has uncommitted changes."""
    state = git_state()
    if state.dirty and not ctx.smoke:
        raise ValueError(f"the working tree differs from commit {state.commit}: commit first, reports come from one")
    if not ctx.store.record.exists():
        record = {"commit": state.commit, "scale": ctx.scale, "started": _now(), "steps": {}, "unfinished": {}}
        write_text(ctx.store.record, json.dumps(record, indent=2))
        return record
    record = json.loads(ctx.store.record.read_text())
    record.setdefault("unfinished", {})  # a record written before attempts' minutes were kept
    if record["commit"] != state.commit or record["scale"] != ctx.scale:
        raise ValueError(
            f"store {ctx.store.folder} holds the {record['scale']} pipeline of commit {record['commit']}, not the"
            f" {ctx.scale} one of {state.commit}: check that commit out, or give another store"
        )
    return record


@contextmanager
def _only_pipeline(store: Store):
    """One pipeline a store at a time: a second would train the same runs twice."""
    try:
        with FileLock(store.folder / "pipeline.lock", timeout=0):
            yield
    except Timeout:
        raise ValueError(f"another make reports is running on store {store.folder}") from None


def _now() -> str:
    return dt.datetime.now(dt.UTC).strftime("%Y-%m-%d %H:%M UTC")
