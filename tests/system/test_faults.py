"""Faults, for real: training and sweep processes stopped with SIGKILL, SIGINT or SIGTERM, and what each leaves."""

import collections
import contextlib
import os
import runpy
import shlex
import shutil
import signal
import subprocess
import sys
import time
from collections.abc import Callable, Sequence
from pathlib import Path

import lightning as L
import mlflow
import optuna
import pytest
import torch
import yaml
from lightning.pytorch.callbacks import Callback
from optuna.trial import TrialState

from stewart.commands import runs
from stewart.config.compose import compose
from stewart.study.prepare import prepare
from stewart.study.spec import SweepSpec
from stewart.study.sweep import run_sweep
from stewart.tracking.heartbeat import PROCESS_TAG, Process, stale
from stewart.training.fitting import RUNS_DIR
from stewart.training.train import train
from tests.conftest import NO_FIGURES, copy_of, forked_context, takes_ctrl_c

DEADLINE_S = 120
POLL_S = 0.25  # s; each look at the store is a query, and the test's process shares the cores with the command's


pytestmark = pytest.mark.slow  # real processes, tens of seconds each: `make test FAST=1` leaves them out


@pytest.fixture
def store(tmp_path, blank_store):
    mlflow.set_tracking_uri(uri := copy_of(blank_store, tmp_path / "mlflow.db"))
    return [
        f"logger.tracking_uri={uri}",
        f"logger.artifact_location={tmp_path / 'artifacts'}",
        f"data.cache_dir={tmp_path / 'cache'}",
        NO_FIGURES,
    ]


class Command:
    """A command running in a process of its own: a fork of the tests' fork server (:func:`forked_context`), which
    has the trainer loaded, running ``python -m <module> argv…`` as a terminal's foreground job would, and read
    through the part of :class:`subprocess.Popen` the tests use. A real process, taking real signals; only the
    imports are not done again. Its stderr goes to the file `stderr` where given, for :meth:`said` to read."""

    def __init__(self, module: str, *argv: str, stderr: Path | None = None) -> None:
        self.stderr = stderr
        target, args = run_as_a_terminals_job, (os.getcwd(), module, argv, None if stderr is None else str(stderr))
        self.process = forked_context().Process(target=target, args=args)
        self.process.start()
        self.pid = self.process.pid

    def poll(self) -> int | None:
        return self.process.exitcode

    def wait(self, timeout: float | None = None) -> int:
        self.process.join(timeout)
        if self.process.exitcode is None:
            raise subprocess.TimeoutExpired(str(self.process), timeout)
        return self.process.exitcode

    def send_signal(self, sig: signal.Signals) -> None:
        os.kill(self.pid, sig)

    def kill(self) -> None:
        self.process.kill()
        self.process.join()

    def said(self) -> list[str]:
        """The lines it wrote to stderr."""
        assert self.stderr is not None, "the command was started without a stderr file"
        return self.stderr.read_text().splitlines()


def run_as_a_terminals_job(cwd: str, module: str, argv: Sequence[str], stderr: str | None) -> None:
    """What a :class:`Command`'s process runs: the command, leading a process group of its own as a terminal's
    foreground job does, taking Ctrl-C as a terminal gives it even where the tests run in the background (which
    leaves SIGINT ignored), its output discarded but for stderr into the file `stderr`, where given."""
    os.setpgid(0, 0)
    signal.signal(signal.SIGINT, signal.default_int_handler)
    os.chdir(cwd)
    quiet = os.open(os.devnull, os.O_WRONLY)
    os.dup2(quiet, 1)
    os.dup2(quiet if stderr is None else os.open(stderr, os.O_WRONLY | os.O_CREAT | os.O_TRUNC), 2)
    sys.argv = [module, *argv]
    runpy.run_module(module, run_name="__main__")


def wait_for(process: Command | Sequence[Command | subprocess.Popen], found: Callable[[], object]) -> object:
    """Poll `found` until it returns a value while every process still runs; fail after DEADLINE_S."""
    processes = [process] if isinstance(process, Command) else process
    deadline = time.monotonic() + DEADLINE_S
    while time.monotonic() < deadline:
        assert all(p.poll() is None for p in processes), "a process ended before the fault could be injected"
        value = found()
        if value is not None:
            return value
        time.sleep(POLL_S)
    raise TimeoutError(f"nothing found in {DEADLINE_S} s")


def checkpointed_runs(status: str | None = None) -> list[str]:
    """The runs (of that status) whose last checkpoint already is in the store."""
    client = mlflow.MlflowClient()
    found = mlflow.search_runs(search_all_experiments=True)
    return [
        str(run_id)
        for run_id, state in zip(found.get("run_id", []), found.get("status", []), strict=True)
        if status in (None, state)
        and "checkpoints/last.ckpt" in {a.path for a in client.list_artifacts(run_id, "checkpoints")}
    ]


def checkpointed_run() -> str | None:
    """A run whose last checkpoint already is in the store."""
    return next(iter(checkpointed_runs()), None)


def stop(process: Command, sig: signal.Signals, group: bool = False) -> int:
    """Send `sig` to the process (or, with `group`, to its process group, as a terminal sends Ctrl-C) until it
    ends, again every 20 s as a user presses Ctrl-C again (training stops at the next step, so one is enough
    unless the machine is very slow); its exit status."""
    try:
        deadline = time.monotonic() + DEADLINE_S
        while time.monotonic() < deadline:
            if group:
                os.killpg(process.pid, sig)
            else:
                process.send_signal(sig)
            try:
                return process.wait(timeout=20)
            except subprocess.TimeoutExpired:
                continue
        raise TimeoutError(f"the process outlived {sig.name} for {DEADLINE_S} s")
    finally:
        with contextlib.suppress(ProcessLookupError):  # the process, and any worker or server it left
            os.killpg(process.pid, signal.SIGKILL)
        process.wait()


class StopAfterAnEpoch(Callback):
    """Ends a resumed run after its next epoch, as early stopping would: a resume takes the run's stored config,
    its 400 epochs included, and one epoch shows that it continues."""

    def on_train_epoch_end(self, trainer: L.Trainer, pl_module: L.LightningModule) -> None:
        trainer.should_stop = True


def test_a_run_killed_with_sigkill_resumes_from_its_mlflow_checkpoint_in_the_same_run(tmp_path, store, capsys):
    process = Command(
        "stewart.commands.train", "experiment=smoke", "trainer.max_epochs=60", "trainer.patience=1000", *store
    )
    run_id = wait_for(process, checkpointed_run)
    with pytest.raises(ValueError, match=f"still running, in process {process.pid}"):
        train(compose([*store, f"resume={run_id}"]))  # two processes must never train one run
    stop(process, signal.SIGKILL)
    client = mlflow.MlflowClient()
    assert client.get_run(run_id).info.status == "RUNNING"  # what a SIGKILL leaves behind
    assert stale(client.get_run(run_id))
    runs.main(["--stale", *store])
    assert run_id in capsys.readouterr().out
    shutil.rmtree(RUNS_DIR / run_id, ignore_errors=True)  # another host: no local checkpoint
    saved = mlflow.artifacts.download_artifacts(
        run_id=run_id, artifact_path="checkpoints/last.ckpt", dst_path=str(tmp_path)
    )
    checkpoint_step = torch.load(saved, map_location="cpu", weights_only=False)["global_step"]
    resumed_at = int(time.time() * 1000)
    train(compose([*store, f"resume={run_id}"]))
    assert len(mlflow.search_runs(search_all_experiments=True)) == 1  # no second run
    assert client.get_run(run_id).info.status == "FINISHED"
    history = client.get_metric_history(run_id, "train/loss")
    assert checkpoint_step > 0
    assert min(m.step for m in history if m.timestamp >= resumed_at) > checkpoint_step  # not from step 0 again
    assert max(m.value for m in client.get_metric_history(run_id, "epoch")) == 59
    logged = collections.Counter(m.step for m in history)
    assert all(count == 1 for step, count in logged.items() if step <= checkpoint_step)


@pytest.mark.parametrize(
    ("signum", "workers"),
    [(signal.SIGINT, 2), (signal.SIGTERM, 1)],
    ids=["ctrl-c-two-workers", "sigterm-one-worker"],
)
def test_ctrl_c_or_sigterm_fails_each_sweep_workers_trial_and_a_rerun_completes_every_point_once(
    tmp_path, store, signum, workers
):
    sweep = tmp_path / "grid.yaml"
    space = {"model.hidden_size": [4, 5]}
    raw = {"study": "grid", "sampler": "grid", "metric": "val/best_loss", "space": space, "seeds": [0]}
    sweep.write_text(
        yaml.safe_dump(raw | {"overrides": ["experiment=smoke", "trainer.max_epochs=400", "trainer.patience=1000"]})
    )
    storage = f"sqlite:///{tmp_path / 'optuna.db'}"
    argv = (str(sweep), "--storage", storage, "--workers", str(workers), *store)
    process = Command("stewart.commands.sweep", *argv, stderr=tmp_path / "stderr.txt")
    children = wait_for(process, lambda: found if len(found := checkpointed_runs("RUNNING")) == workers else None)
    # a terminal's Ctrl-C reaches every process of its foreground group: the host and its workers
    assert stop(process, signum, group=workers > 1) == 128 + signum
    said = process.said()
    name = "Ctrl-C" if signum == signal.SIGINT else "SIGTERM"
    rerun_it = shlex.join(["stewart-sweep", *argv])
    assert (
        said[-1] == f"stewart-sweep: stopped by {name}; its finished trials are kept; rerun `{rerun_it}` for the rest"
    )
    assert not [line for line in said if "Traceback" in line]  # from the host, nor from a worker
    study = optuna.load_study(study_name="grid", storage=storage)
    assert [t.state for t in study.get_trials() if t.state != TrialState.WAITING] == [TrialState.FAIL] * workers
    client = mlflow.MlflowClient()
    assert {client.get_run(child).info.status for child in children} == {"KILLED"}
    assert client.get_run(study.user_attrs["mlflow_parent_run_id"]).info.status == "KILLED"  # and the study's
    rerun = raw | {"overrides": ("experiment=smoke",)}  # the same points at the smoke budget, to keep the test short
    run_sweep(SweepSpec(**rerun), storage, extra=store)
    done = [
        t for t in optuna.load_study(study_name="grid", storage=storage).get_trials() if t.state == TrialState.COMPLETE
    ]
    assert sorted(t.params["model.hidden_size"] for t in done) == [4, 5]
    assert client.get_run(study.user_attrs["mlflow_parent_run_id"]).info.status == "FINISHED"


@pytest.mark.parametrize("signum", [signal.SIGINT, signal.SIGTERM], ids=["ctrl-c", "sigterm"])
def test_ctrl_c_or_sigterm_ends_a_training_process_and_its_run_killed_with_one_line_and_it_resumes(
    tmp_path, store, signum
):
    argv = ("experiment=smoke", "trainer.max_epochs=400", "trainer.patience=1000", *store)
    process = Command("stewart.commands.train", *argv, stderr=tmp_path / "stderr.txt")
    run_id = wait_for(process, checkpointed_run)
    assert stop(process, signum) == 128 + signum  # as a shell reports a process the signal ended: 130, 143
    assert mlflow.MlflowClient().get_run(run_id).info.status == "KILLED"
    said = process.said()
    name = "Ctrl-C" if signum == signal.SIGINT else "SIGTERM"
    assert said[-1] == (
        f"stewart-train: stopped by {name}; run {run_id} is KILLED; resume it with `stewart-train resume={run_id}`"
    )
    assert not [line for line in said if "Traceback" in line]
    train(compose([*store, f"resume={run_id}"]), callbacks=[StopAfterAnEpoch()])  # what a scheduler's requeue does
    assert mlflow.MlflowClient().get_run(run_id).info.status == "FINISHED"


def test_ctrl_c_of_a_parallel_multirun_ends_its_jobs_and_their_parent_killed_with_one_line(tmp_path, store):
    # a fresh interpreter, not a fork: the parent run ends as the multirun's process exits (atexit), and joblib
    # kills its workers as it stops, before their runs could end themselves
    argv = ["--multirun", "experiment=smoke", "trainer.max_epochs=400", "trainer.patience=1000", *store]
    argv += ["model.hidden_size=4,6", "hydra/launcher=joblib", "hydra.launcher.n_jobs=2"]
    argv += [f"hydra.sweep.dir={tmp_path / 'multirun'}"]
    with (tmp_path / "stderr.txt").open("w") as stderr:
        process = subprocess.Popen(
            [sys.executable, "-m", "stewart.commands.train", *argv],
            stdout=subprocess.DEVNULL, stderr=stderr, start_new_session=True, preexec_fn=takes_ctrl_c,
        )  # fmt: skip
    jobs = wait_for([process], lambda: found if len(found := checkpointed_runs("RUNNING")) == 2 else None)
    assert stop(process, signal.SIGINT, group=True) == 130
    client = mlflow.MlflowClient()
    parent = client.get_run(jobs[0]).data.tags["mlflow.parentRunId"]
    assert {client.get_run(run_id).info.status for run_id in [*jobs, parent]} == {"KILLED"}
    said = (tmp_path / "stderr.txt").read_text().splitlines()
    assert said[-1] == "stewart-train: stopped by Ctrl-C"
    assert not [line for line in said if "Traceback" in line]


def test_a_sweep_worker_killed_mid_trial_leaves_its_point_to_the_survivor_and_its_run_killed(tmp_path, store):
    sweep = tmp_path / "grid.yaml"
    raw = {"study": "grid", "sampler": "grid", "metric": "val/best_loss", "space": {"model.hidden_size": [4, 5]}}
    overrides = ["experiment=smoke", "trainer.max_epochs=30", "trainer.patience=1000"]
    sweep.write_text(yaml.safe_dump(raw | {"overrides": overrides}))
    storage = f"sqlite:///{tmp_path / 'optuna.db'}"
    prepare(SweepSpec.load(sweep), storage, store)  # the first host creates the study (README)
    workers = [
        Command("stewart.commands.sweep", str(sweep), "--storage", storage, "--heartbeat", "1", *store) for _ in "ab"
    ]
    try:
        both = wait_for(workers, lambda: found if len(found := checkpointed_runs("RUNNING")) == 2 else None)
        client = mlflow.MlflowClient()
        pids = {Process.parse(client.get_run(run).data.tags[PROCESS_TAG]).pid: run for run in both}
        victim, survivor = sorted(workers, key=lambda worker: worker.pid not in pids)
        stop(victim, signal.SIGKILL)
        assert survivor.wait(timeout=DEADLINE_S) == 0  # every point done
    finally:
        for worker in workers:
            worker.kill()
    found = optuna.load_study(study_name="grid", storage=storage).get_trials()
    done = sorted(t.params["model.hidden_size"] for t in found if t.state == TrialState.COMPLETE)
    assert done == [4, 5]  # each exactly once, the dead worker's point by the survivor
    assert [t.state for t in found].count(TrialState.FAIL) == 1
    assert client.get_run(pids[victim.pid]).info.status == "KILLED"
    assert set(mlflow.search_runs(search_all_experiments=True)["status"]) == {"FINISHED", "KILLED"}
