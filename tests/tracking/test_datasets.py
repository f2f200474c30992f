"""Logging one dataset from several runs at once: every run gets its input, none fails on the race."""

import os
import uuid

import mlflow
import psycopg
import pytest
from mlflow.data.code_dataset_source import CodeDatasetSource
from mlflow.data.meta_dataset import MetaDataset

from stewart.tracking.datasets import log_input
from tests.tracking.conftest import released_at_a_barrier

WORKERS, ROUNDS = 4, 6


def worker(uri: str, experiment_id: str, barrier, failures, _found) -> None:
    """One run; each round, at the barrier with the others, log that round's dataset to it."""
    mlflow.set_tracking_uri(uri)
    with mlflow.start_run(experiment_id=experiment_id):
        for k in range(ROUNDS):
            dataset = MetaDataset(CodeDatasetSource(tags={"round": str(k)}), name="shared", digest=f"round{k}")
            barrier.wait(timeout=60)
            try:
                log_input(dataset, context="training", tags={"round": str(k)})
            except Exception as error:
                failures.append(f"{os.getpid()} round {k}: {type(error).__name__}: {error}")


@pytest.mark.slow
@pytest.mark.parametrize("store", ["sqlite", "postgresql"])
def test_workers_released_at_once_all_log_the_same_dataset(store, tmp_path, request):
    if store == "sqlite":
        uri = f"sqlite:///{tmp_path / 'mlflow.db'}"
    else:  # a schema of its own (the database also holds an Optuna store, whose alembic_version is not MLflow's)
        url = request.getfixturevalue("postgres_url")
        schema = f"race_{uuid.uuid4().hex[:8]}"
        with psycopg.connect(url, autocommit=True) as connection:
            connection.execute(f"CREATE SCHEMA {schema}")
        # SQLAlchemy's psycopg 3 driver, the one the dev extra installs, with the schema first on the search path
        uri = f"{url.replace('postgresql://', 'postgresql+psycopg://', 1)}?options=-csearch_path%3D{schema}"
    mlflow.set_tracking_uri(uri)
    experiment = mlflow.create_experiment(f"race-{tmp_path.name}", artifact_location=(tmp_path / "a").as_uri())
    failures, _ = released_at_a_barrier(worker, WORKERS, uri, experiment)
    assert failures == []
    runs = mlflow.search_runs([experiment], output_format="list")
    assert len(runs) == WORKERS
    for run in runs:
        assert sorted(d.dataset.digest for d in run.inputs.dataset_inputs) == [f"round{k}" for k in range(ROUNDS)]
