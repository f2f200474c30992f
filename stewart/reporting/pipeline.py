"""``make reports``: every committed report rebuilt from nothing, into one store, from one commit.

The pipeline is the project's own commands in order (:data:`stewart.reporting.steps.STEPS`): the studies and
runs each report reads, the suite scores, then the reports and benchmarks. Each step is run as a user would run
it, in a subprocess with the store's MLflow and Optuna URLs, its output kept in ``<store>/logs/<step>.log``.
Finished steps are written to ``<store>/pipeline.json`` as they end, so a rerun skips them; an interrupted sweep
resumes through its Optuna study and an interrupted training through ``resume=<run>``. A step that fails stops the
pipeline with its one-line error; what finished stays.

At ``smoke`` scale (:mod:`stewart.reporting.steps`) the same steps run in a few minutes: CI runs it, so the
pipeline cannot rot. Its reports go into the store's folder, never over the committed ones.
"""

from __future__ import annotations

import datetime as dt
import json
import os
import subprocess
import threading
import time
from collections.abc import Callable, Iterator, Sequence
from contextlib import contextmanager
from pathlib import Path
from typing import TextIO

from filelock import FileLock, Timeout

from stewart.core.atomic import write_text
from stewart.core.paths import PROJECT_ROOT
from stewart.core.provenance import git_state
from stewart.reporting.steps import STEPS, Context, Step, Store

MINUTES_FILE = "minutes.json"  # each step's measured minutes, beside the reports
TALLY_S = 60.0  # s; how often a running step's minutes go into the record: an interruption loses at most this
STOP_GRACE_S = 120.0  # s; how long a stopped pipeline waits for its step's command to end its run (a training step)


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
