"""`stewart-train`: a mistyped value or an unknown key named, one MLflow run a multirun job, and each run named
for what it is."""

import subprocess
import sys

import pytest
from hydra.errors import ConfigCompositionException

from stewart.commands import train
from stewart.config.schemas import RunSpec
from stewart.tracking import multirun as multirun_module
from stewart.tracking.runs import tracked_run
from stewart.tracking.spec import LoggerSpec
from stewart.training import train as train_module
from tests.conftest import logged_runs, run_command, smoke


@pytest.mark.parametrize(
    ("overrides", "key"),
    [
        (["model.hidden_size=abc"], "model.hidden_size"),
        (["optim.schedule=linear"], "optim.schedule"),
        (["model.skip=maybe"], "model.skip"),
        (["model=mlp", "model.activation=relu"], "model.activation"),
        (["model.initial_state=random"], "model.initial_state"),
        (["model=mlp", "model.initial_state=learned"], "model.initial_state"),
        (["trainer.accelerator=tpu"], "trainer.accelerator"),
        (["trainer.devices=0"], "trainer.devices"),
        (["trainer.precision=8-bit"], "trainer.precision"),
    ],
)
def test_a_mistyped_value_is_a_clear_error(store, overrides, key):
    with pytest.raises(ValueError, match=key.replace(".", r"\.")):
        RunSpec.from_config(smoke(store, *overrides))


def test_an_unknown_key_is_an_error_naming_it_and_the_keys_its_kind_has(store):
    with pytest.raises(ValueError, match=r"model\.hiden_size: no such key in a LSTMSpec \(its keys: name, num_layers"):
        smoke(store, "model.hiden_size=4")


def test_an_unknown_option_is_hydras_own_error(store):
    with pytest.raises(ConfigCompositionException, match="kalman"):
        smoke(store, "model=kalman")


def multirun(store, tmp_path, *launcher: str) -> list[str]:
    """stewart-train's arguments for a two-job multirun of smoke trainings into `store`."""
    sweep_dir = f"hydra.sweep.dir={tmp_path / 'multirun'}"
    return ["--multirun", "experiment=smoke", "model.hidden_size=4,6", *store, sweep_dir, *launcher]


def assert_one_finished_run_a_job(store) -> None:
    everything = logged_runs(smoke(store))
    parent = everything[everything["tags.experiment_preset"] == "multirun"]
    assert len(parent) == 1  # one parent, named for the sweep and tagged with its folder
    assert parent["tags.mlflow.runName"].iloc[0].startswith("experiment=smoke model.hidden_size=4,6")
    assert parent.status.iloc[0] == "FINISHED"
    found = everything[everything["tags.mlflow.parentRunId"] == parent.run_id.iloc[0]]
    assert sorted(found["tags.multirun_job"]) == ["0", "1"]
    assert set(found["tags.multirun"]) == set(parent["tags.multirun"])
    assert sorted(found["params.model.hidden_size"]) == ["4", "6"]
    assert set(found.status) == {"FINISHED"}
    # named by what the job overrides, not by a name drawn from the seeded `random` (the same for both)
    assert sorted(found["tags.mlflow.runName"]) == [
        "smoke·lstm model.hidden_size=4 s0",
        "smoke·lstm model.hidden_size=6 s0",
    ]


def test_a_multirun_on_hydras_basic_launcher_runs_one_job_after_the_other_one_mlflow_run_each(
    store, tmp_path, monkeypatch
):
    run_command(train.main, monkeypatch, *multirun(store, tmp_path))
    assert_one_finished_run_a_job(store)


def test_a_stopped_multirun_ends_its_job_killed_saying_how_to_resume_it_and_its_parent_killed_at_exit(
    store, tmp_path, monkeypatch, capsys
):
    def stopped_at_once(cfg, callbacks=(), tags=None, name=None, on_start=None):  # Ctrl-C in the first job's run
        with tracked_run(LoggerSpec.from_config(cfg.logger), name, tags=tags):
            raise KeyboardInterrupt

    at_exit = []  # what the process would run as it exits: this one is pytest's, which goes on
    monkeypatch.setattr(multirun_module.atexit, "register", lambda call, *args: at_exit.append((call, args)))
    monkeypatch.setattr(train_module, "train", stopped_at_once)
    with pytest.raises(SystemExit) as stop:
        run_command(train.main, monkeypatch, *multirun(store, tmp_path))
    assert stop.value.code == 130
    for call, args in at_exit:
        call(*args)
    everything = logged_runs(smoke(store))
    parent = everything[everything["tags.experiment_preset"] == "multirun"]
    job = everything[everything["tags.mlflow.parentRunId"] == parent.run_id.iloc[0]]
    assert (list(parent.status), list(job.status)) == (["KILLED"], ["KILLED"])  # the second job never started
    run_id = job.run_id.iloc[0]
    assert capsys.readouterr().err.splitlines()[-1] == (
        f"stewart-train: stopped by Ctrl-C; run {run_id} is KILLED; resume it with `stewart-train resume={run_id}`"
    )


@pytest.mark.slow
@pytest.mark.parametrize(
    "launcher",
    [
        ["hydra/launcher=joblib", "hydra.launcher.n_jobs=2"],  # local processes side by side
        ["hydra/launcher=submitit_local", "hydra.launcher.timeout_min=10"],  # SLURM's path, run locally
    ],
    ids=["joblib", "submitit_local"],
)
def test_a_multirun_on_a_parallel_launcher_runs_one_mlflow_run_a_job(store, tmp_path, launcher):
    command = [sys.executable, "-m", "stewart.commands.train", *multirun(store, tmp_path, *launcher)]
    subprocess.run(command, check=True, capture_output=True, timeout=600)
    assert_one_finished_run_a_job(store)
