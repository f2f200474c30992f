"""`make reports`: steps run in order into one store, a finished step is skipped on a rerun, a failed one stops
the pipeline with its one line and runs again on the next, and one store holds one commit's pipeline."""

import json
import os
import shlex
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest
from filelock import FileLock

from stewart.commands import benchmark, report
from stewart.config.compose import compose
from stewart.config.schemas import RunSpec
from stewart.core.paths import CONF_DIR, PROJECT_ROOT
from stewart.core.provenance import git_state
from stewart.reporting import pipeline
from stewart.reporting import steps as pipeline_steps
from stewart.reporting.pipeline import StepFailed, run_pipeline
from stewart.reporting.steps import Context, Step, Store, chosen_steps
from stewart.study.spec import SweepSpec, first_point, overrides_of
from tests.conftest import copy_of, takes_ctrl_c


def python_step(name: str, code: str) -> Step:
    """A step whose one command runs `code` in a fresh interpreter."""
    return Step(name, "test", lambda ctx: [[sys.executable, "-c", code]])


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
    assert list(json.loads(ctx.store.record.read_text())["unfinished"]) == ["two"]  # its minutes are kept

    gate.touch()
    lines.clear()
    took = run_pipeline(ctx, steps, lines.append)
    assert list(took) == ["two", "three"]
    assert done.read_text().split() == ["one", "two", "three"]  # one ran once in all
    assert "done before" in lines[0]
    assert [line.split()[2] for line in lines[1:]] == ["two", "two", "three", "three"]  # as each starts and ends
    assert all("started" in line for line in lines[1::2])
    assert all("took" in line for line in lines[2::2])

    assert run_pipeline(ctx, steps, lines.append) == {}  # all done: nothing runs again
    assert json.loads(ctx.store.record.read_text())["unfinished"] == {}


def unfinished_minutes(ctx: Context, step: str) -> float:
    record = ctx.store.record
    return json.loads(record.read_text()).get("unfinished", {}).get(step, 0.0) if record.exists() else 0.0


@pytest.mark.slow
def test_a_step_killed_outright_keeps_its_minutes_and_its_line_counts_them_when_it_finishes(ctx):
    pipeline_process = f"""
import sys
from pathlib import Path
from stewart.reporting import pipeline
from stewart.reporting.steps import Context, Step, Store
pipeline.TALLY_S = 0.2
step = Step("slow", "test", lambda ctx: [[sys.executable, "-c", "import time; time.sleep(120)"]])
pipeline.run_pipeline(Context(Store(Path({str(ctx.store.folder)!r})), "smoke", Path("out")), [step])
"""
    process = subprocess.Popen([sys.executable, "-c", pipeline_process], cwd=PROJECT_ROOT, start_new_session=True)
    try:
        deadline = time.monotonic() + 60
        while unfinished_minutes(ctx, "slow") < 0.05:  # 3 s of the step, tallied
            assert process.poll() is None
            assert time.monotonic() < deadline
            time.sleep(0.1)
    finally:
        os.killpg(process.pid, signal.SIGKILL)  # the pipeline and its step's command, as a lost session does
        process.wait(timeout=20)
    before = unfinished_minutes(ctx, "slow")
    lines: list[str] = []
    took = run_pipeline(ctx, [python_step("slow", "pass")], lines.append)
    assert took["slow"] >= before
    assert lines[-1].endswith(f"took {took['slow']:.1f} min ({before:.1f} of them in attempts interrupted before)")


@pytest.mark.slow
@pytest.mark.parametrize("signum", [signal.SIGINT, signal.SIGTERM], ids=["ctrl-c", "sigterm"])
def test_ctrl_c_or_sigterm_lets_the_steps_command_end_then_make_reports_stops_with_one_line(ctx, tmp_path, signum):
    started, ended, stderr = tmp_path / "started", tmp_path / "ended", tmp_path / "stderr.txt"
    command = f"""
import signal, sys, time
def stop(*_):
    time.sleep(1)  # a training ends its step, then its run KILLED
    open({str(ended)!r}, "w").write("run KILLED")
    sys.exit(130)
signal.signal(signal.SIGINT, stop)
signal.signal(signal.SIGTERM, stop)
open({str(started)!r}, "w").close()
time.sleep(60)
"""
    argv = ["--scale", "smoke", "--store", str(ctx.store.folder), "--out", str(ctx.out)]
    pipeline_process = f"""
import sys
from stewart.commands import reports
from stewart.reporting import pipeline
from stewart.reporting import steps as pipeline_steps
step = pipeline_steps.Step("step", "test", lambda ctx: [[sys.executable, "-c", {command!r}]])
reports.chosen_steps = lambda names: [step]  # make reports, with one step
sys.argv = ["stewart-reports", *{argv!r}]
reports.main()
"""
    with stderr.open("w") as sink:
        process = subprocess.Popen(
            [sys.executable, "-c", pipeline_process],
            cwd=PROJECT_ROOT, start_new_session=True, stderr=sink, preexec_fn=takes_ctrl_c,
        )  # fmt: skip
    try:
        deadline = time.monotonic() + 60
        while not started.exists():
            assert process.poll() is None
            assert time.monotonic() < deadline
            time.sleep(0.1)
        os.killpg(process.pid, signum)  # Ctrl-C at the terminal (a scheduler's SIGTERM): the pipeline and its step
        assert process.wait(timeout=60) == 128 + signum
    finally:
        if process.poll() is None:
            os.killpg(process.pid, signal.SIGKILL)
            process.wait()
    assert ended.read_text() == "run KILLED"  # not killed mid-way by the pipeline as it stopped
    assert "step" not in json.loads(ctx.store.record.read_text())["steps"]
    name = "Ctrl-C" if signum == signal.SIGINT else "SIGTERM"
    go_on = f"rerun `{shlex.join(['stewart-reports', *argv])}` (or `make reports`) to go on from the one it stopped in"
    said = stderr.read_text().splitlines()
    assert said == [f"stewart-reports: stopped by {name}; the steps it finished are kept; {go_on}"]


def test_each_line_gives_the_step_its_kind_and_its_estimated_and_actual_minutes(tmp_path, ctx):
    lines: list[str] = []
    run_pipeline(ctx, [python_step("only", "pass")], lines.append)
    assert len(lines) == 2
    for line in lines:
        head, _ = line.split("estimated")
        assert head.split() == ["[", "1/1]", "only", "test"]
    assert lines[0].endswith(f"its output: {ctx.store.log('only')}")  # where to watch a long step from the start
    assert "started" in lines[0]
    assert lines[1].endswith("min")
    assert "took" in lines[1]


def test_a_full_scale_step_is_skipped_at_smoke_scale_and_says_so(tmp_path, ctx):
    done = tmp_path / "done.txt"
    lines: list[str] = []
    steps = [Step("long", "test", lambda c: [[sys.executable, "-c", appending(done, "long")]], smoke=False)]
    run_pipeline(ctx, [*steps, python_step("short", appending(done, "short"))], lines.append)
    assert done.read_text() == "short "
    assert lines[0].endswith("skipped at smoke scale")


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
    for step in pipeline_steps.STEPS:
        if step.kind == "sweep":
            assert SweepSpec.load(PROJECT_ROOT / "sweeps" / f"{step.name}.yaml").study == step.name
        if step.kind == "train":
            assert (CONF_DIR / "experiment" / f"{step.name}.yaml").exists(), step.name
    reports, benchmarks = help_text(report.main, capsys), help_text(benchmark.main, capsys)
    for step in pipeline_steps.STEPS:
        what = step.name.split()[-1]
        if step.kind == "report":
            assert f"  {what} " in reports, step.name
        if step.kind == "benchmark":
            assert what in benchmarks.split("{", 1)[1].split("}", 1)[0].split(","), step.name


@pytest.mark.parametrize("scale", ["smoke", "full"])
def test_every_training_and_study_step_composes_a_valid_run_from_the_command_it_builds(tmp_path, blank_store, scale):
    """CI runs only the rate estimator's steps whole: a preset or a smoke override that no longer composes, in
    any other step, fails here."""
    ctx = Context(Store(tmp_path / "store"), scale, tmp_path / "reports")
    copy_of(blank_store, ctx.store.folder / "mlflow.db")
    for step in pipeline_steps.STEPS:
        if step.kind == "train":
            (argv,) = step.commands(ctx)
            assert RunSpec.from_config(compose(argv[3:])).preset == step.name
        if step.kind == "sweep":
            (argv,) = step.commands(ctx)
            path, *rest = argv[3:]
            options = {k for k, arg in enumerate(rest) if arg.startswith("--")}  # --storage URL, --workers N, …
            overrides = [arg for k, arg in enumerate(rest) if not {k, k - 1} & options]
            spec = SweepSpec.load(path)
            RunSpec.from_config(compose(overrides_of(spec, first_point(spec), overrides)))


def test_named_steps_run_in_the_pipelines_order_and_a_name_it_lacks_is_refused_naming_it():
    assert [s.name for s in chosen_steps(["report rate-gate", "rate_gate"])] == ["rate_gate", "report rate-gate"]
    assert chosen_steps([]) == pipeline_steps.STEPS
    with pytest.raises(ValueError, match="no step named 'rate gate'"):
        chosen_steps(["rate gate", "rate_gate"])


def test_the_steps_ci_runs_are_the_pipelines():
    ci = shlex.split((PROJECT_ROOT / ".ci" / "run").read_text(), comments=True)
    named = [ci[k + 1].rstrip(")") for k, arg in enumerate(ci) if arg.endswith("--step")]
    assert len(named) >= 4
    assert {s.name for s in chosen_steps(named)} == set(named)


def test_the_realtime_benchmark_runs_without_a_learned_filter_in_a_store_that_holds_none(ctx, blank_store):
    copy_of(blank_store, ctx.store.folder / "mlflow.db")
    (argv,) = pipeline_steps.benchmark("realtime").commands(ctx)
    assert "--filter" not in argv
    assert f"logger.tracking_uri={ctx.store.tracking_uri}" in argv


def test_smoke_scale_shrinks_the_suite_and_keeps_the_store(ctx):
    overrides = pipeline_steps.suite_overrides(ctx, ["encoder_10um"])
    composed = compose([*overrides, "run=none"], "evaluate")
    assert set(composed.suite.sensors) == {"encoder_10um"}
    assert {f.trajectories for f in composed.suite.families.values()} == {pipeline_steps.SMOKE_SUITE_TRAJECTORIES}
    parts = (composed.suite.validation_trajectories, composed.suite.oracle_trajectories)
    assert parts == (pipeline_steps.SMOKE_SUITE_TRAJECTORIES,) * 2
    assert composed.logger.tracking_uri == ctx.store.tracking_uri


def test_smoke_scale_scores_a_rate_estimators_trials_on_the_suites_smoke_size(ctx, tmp_path):
    full = Context(Store(tmp_path / "full"), "full", tmp_path / "reports")
    for name in ("rate_gate", "rate_gate_gru", "rate_gate_gru_fixed"):
        (step,) = [s for s in pipeline_steps.STEPS if s.name == name]
        (smoke,), (whole,) = step.commands(ctx), step.commands(full)
        assert f"eval.suite_trajectories={pipeline_steps.SMOKE_SUITE_TRAJECTORIES}" in smoke
        assert not any(arg.startswith("eval.suite_trajectories") for arg in whole)


@pytest.mark.parametrize("workers", [1, 2])
def test_a_sweep_step_runs_the_workers_the_pipeline_is_given(tmp_path, workers):
    ctx = Context(Store(tmp_path / "store"), "full", tmp_path / "reports", workers)
    for step in pipeline_steps.STEPS:
        if step.kind == "sweep":
            (argv,) = step.commands(ctx)
            assert argv[argv.index("--workers") + 1] == str(workers), step.name


def test_a_full_scale_step_records_its_minutes_beside_the_reports_and_the_next_run_estimates_from_them(tmp_path):
    full = Context(Store(tmp_path / "store"), "full", tmp_path / "reports")
    lines: list[str] = []
    with pytest.MonkeyPatch.context() as patch:
        patch.setattr(pipeline, "git_state", lambda: git_state().__class__(commit="abc1234", dirty=False))
        run_pipeline(full, [python_step("only", "import time; time.sleep(1.0)")], lines.append)
    assert "estimated not measured yet" in lines[0]
    entry = pipeline.measured_minutes(tmp_path / "reports")["only"]
    assert entry["commit"] == "abc1234"
    assert 0 < entry["minutes"] < 1
    assert json.loads(pipeline.minutes_file(tmp_path / "reports").read_text()) == {"only": entry}
    again = Context(Store(tmp_path / "again"), "smoke", tmp_path / "reports")
    run_pipeline(again, [python_step("only", "pass")], lines.append)  # smoke scale leaves the minutes alone
    assert pipeline.measured_minutes(tmp_path / "reports") == {"only": entry}
    assert pipeline._estimate(python_step("only", "pass"), full) == f"{entry['minutes']:g} min"
