"""`make reports`: steps run in order into one store, a finished step is skipped on a rerun, a failed one stops
the pipeline with its one line and runs again on the next, and one store holds one commit's pipeline."""

import json
import sys
from pathlib import Path

import pytest
from filelock import FileLock

from stewart.commands import benchmark, report
from stewart.config.compose import compose
from stewart.core.paths import CONF_DIR, PROJECT_ROOT
from stewart.core.provenance import git_state
from stewart.reporting import pipeline
from stewart.reporting.pipeline import Context, Step, StepFailed, Store, run_pipeline
from stewart.study.spec import SweepSpec


def python_step(name: str, code: str) -> Step:
    """A step whose one command runs `code` in a fresh interpreter."""
    return Step(name, "test", 1.0, lambda ctx: [[sys.executable, "-c", code]])


def appending(path: Path, word: str) -> str:
    """Code that appends `word` to `path`: what a step did, and how often."""
    return f"open({str(path)!r}, 'a').write({word!r} + ' ')"


@pytest.fixture
def ctx(tmp_path):
    return Context(Store(tmp_path / "store"), "smoke", tmp_path / "reports")


def test_a_failed_step_stops_with_its_one_line_keeps_what_finished_and_a_rerun_goes_on_from_it(tmp_path, ctx):
    done, gate = tmp_path / "done.txt", tmp_path / "gate"
    fails_until_gate = (
        f"import pathlib, sys; pathlib.Path({str(gate)!r}).exists() or sys.exit('no gate: create it first');"
        + appending(done, "two")
    )
    steps = [
        python_step("one", appending(done, "one")),
        python_step("two", fails_until_gate),
        python_step("three", appending(done, "three")),
    ]
    lines: list[str] = []
    with pytest.raises(StepFailed, match="step 'two' failed: no gate: create it first"):
        run_pipeline(ctx, steps, lines.append)
    assert done.read_text().split() == ["one"]  # three never started
    assert list(json.loads(ctx.store.record.read_text())["steps"]) == ["one"]
    assert lines[-1].startswith("[ 2/3] two")
    assert "FAILED" in lines[-1]
    assert "no gate" in ctx.store.log("two").read_text()

    gate.touch()
    lines.clear()
    took = run_pipeline(ctx, steps, lines.append)
    assert list(took) == ["two", "three"]
    assert done.read_text().split() == ["one", "two", "three"]  # one ran once in all
    assert "done before" in lines[0]
    assert all("took" in line for line in lines[1:])
    assert len(lines) == len(steps)  # one line a step

    assert run_pipeline(ctx, steps, lines.append) == {}  # all done: nothing runs again


def test_each_line_gives_the_step_its_kind_and_its_estimated_and_actual_minutes(tmp_path, ctx):
    lines: list[str] = []
    run_pipeline(ctx, [python_step("only", "pass")], lines.append)
    head, took = lines[0].split("estimated")
    assert head.split() == ["[", "1/1]", "only", "test"]
    assert took.endswith("min")
    assert "took" in took


def test_a_store_holds_one_commits_pipeline(ctx):
    ctx.store.folder.mkdir(parents=True)
    other = {"commit": "0" * 40, "scale": "smoke", "started": "then", "steps": {}}
    ctx.store.record.write_text(json.dumps(other))
    with pytest.raises(ValueError, match=f"pipeline of commit {'0' * 40}"):
        run_pipeline(ctx, [python_step("only", "pass")], print)


def test_a_store_holds_one_scale(ctx):
    ctx.store.folder.mkdir(parents=True)
    full = {"commit": git_state().commit, "scale": "full", "started": "then", "steps": {}}
    ctx.store.record.write_text(json.dumps(full))
    with pytest.raises(ValueError, match="holds the full pipeline"):
        run_pipeline(ctx, [python_step("only", "pass")], print)


def test_two_pipelines_never_share_a_store(ctx):
    ctx.store.folder.mkdir(parents=True)
    with FileLock(ctx.store.folder / "pipeline.lock"), pytest.raises(ValueError, match="another make reports"):
        run_pipeline(ctx, [python_step("only", "pass")], print)


def help_text(main, capsys) -> str:
    with pytest.raises(SystemExit):
        main(["--help"])
    return capsys.readouterr().out


def test_every_step_names_a_sweep_preset_report_and_benchmark_that_exist(capsys):
    for step in pipeline.STEPS:
        if step.kind == "sweep":
            assert SweepSpec.load(PROJECT_ROOT / "sweeps" / f"{step.name}.yaml").study == step.name
        if step.kind == "train":
            assert (CONF_DIR / "experiment" / f"{step.name}.yaml").exists(), step.name
    reports, benchmarks = help_text(report.main, capsys), help_text(benchmark.main, capsys)
    for step in pipeline.STEPS:
        what = step.name.split()[-1]
        if step.kind == "report" and what != "ablations":
            assert f"--{what}" in reports, step.name
        if step.kind == "benchmark":
            assert what in benchmarks.split("{", 1)[1].split("}", 1)[0].split(","), step.name


def test_smoke_scale_shrinks_the_suite_and_keeps_the_store(ctx):
    overrides = pipeline.suite_overrides(ctx, ["encoder_10um"])
    composed = compose([*overrides, "run=none"], "evaluate")
    assert set(composed.suite.sensors) == {"encoder_10um"}
    assert {f.trajectories for f in composed.suite.families.values()} == {pipeline.SMOKE_SUITE_TRAJECTORIES}
    assert composed.logger.tracking_uri == ctx.store.tracking_uri
