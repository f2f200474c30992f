"""Registrations of one model name at the same moment (sweep hosts registering their champions, say): each
gets its own version, the alias points at one of them, and none fails on the race."""

import os

import mlflow
import mlflow.pyfunc
import pytest

from stewart.deploy.registry import register
from stewart.tracking.spec import LoggerSpec
from stewart.tracking.store import MODEL_NAME
from tests.tracking.conftest import released_at_a_barrier

WORKERS, ROUNDS = 4, 3


class Echo(mlflow.pyfunc.PythonModel):
    """A logged model as small as one can be: what is registered does not matter here."""

    def predict(self, context, model_input):
        return model_input


def worker(uri: str, folder: str, run_id: str, barrier, failures, versions) -> None:
    """Each round, at the barrier with the others, register the run under that round's name and alias."""
    logger = LoggerSpec(tracking_uri=uri, artifact_location=folder, experiment_name="stewart")
    for k in range(ROUNDS):
        barrier.wait(timeout=60)
        try:
            versions.append((k, register(logger, run_id, f"race{k}", "champion").version))
        except Exception as error:
            failures.append(f"{os.getpid()} round {k}: {type(error).__name__}: {error}")


@pytest.mark.slow
def test_registrations_at_once_each_get_a_version_and_the_alias_points_at_one(tmp_path):
    uri = f"sqlite:///{tmp_path / 'mlflow.db'}"
    mlflow.set_tracking_uri(uri)
    experiment = mlflow.create_experiment("stewart", artifact_location=str(tmp_path / "a"))
    with mlflow.start_run(experiment_id=experiment) as run:
        # requirements given, so that MLflow does not load the model in a fresh interpreter to infer them
        mlflow.pyfunc.log_model(name=MODEL_NAME, python_model=Echo(), pip_requirements=[])
    failures, versions = released_at_a_barrier(worker, WORKERS, uri, str(tmp_path / "a"), run.info.run_id)
    assert failures == []
    client = mlflow.MlflowClient()
    for k in range(ROUNDS):
        mine = sorted(int(v) for round_, v in versions if round_ == k)
        assert mine == list(range(1, WORKERS + 1))  # one version each
        assert int(client.get_model_version_by_alias(f"race{k}", "champion").version) in mine
