"""`stewart-train`: a mistyped value or an unknown key named, and one MLflow run a multirun job."""

import subprocess
import sys

import pytest
from hydra.errors import ConfigCompositionException

from stewart.config.schemas import RunSpec
from tests.conftest import logged_runs, smoke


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


def test_an_unknown_key_is_rejected_by_hydra(store):
    with pytest.raises(ConfigCompositionException, match="hiden_size"):
        smoke(store, "model.hiden_size=4")


@pytest.mark.parametrize(
    "launcher",
    [
        [],  # Hydra's basic launcher: one job after the other
        pytest.param(["hydra/launcher=joblib", "hydra.launcher.n_jobs=2"], marks=pytest.mark.slow, id="joblib"),
        pytest.param(  # SLURM's path, run locally
            ["hydra/launcher=submitit_local", "hydra.launcher.timeout_min=10"], marks=pytest.mark.slow, id="submitit"
        ),
    ],
    ids=["basic", "joblib", "submitit_local"],
)
def test_multirun_launches_one_mlflow_run_a_job(store, tmp_path, launcher):
    subprocess.run(
        [
            sys.executable,
            "-m",
            "stewart.commands.train",
            "--multirun",
            "experiment=smoke",
            "model.hidden_size=4,6",
            *store,
            f"hydra.sweep.dir={tmp_path / 'multirun'}",
            *launcher,
        ],
        check=True,
        capture_output=True,
        timeout=600,
    )
    found = logged_runs(smoke(store))
    assert sorted(found["params.model.hidden_size"]) == ["4", "6"]
    assert set(found.status) == {"FINISHED"}
