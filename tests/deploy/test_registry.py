"""The registry: each version moves the alias, loads by its URI, and a missing model is named."""

import mlflow
import numpy as np
import pytest

from stewart.commands import register as register_command
from stewart.deploy import registry
from stewart.solvers.learned import LearnedFK
from stewart.tracking.store import experiment_id, source_run
from tests.conftest import run_command


def test_registering_moves_the_alias_to_each_new_version_and_loads_by_registry_uri(trained, capsys, monkeypatch):
    store, logger, run_id = trained
    first = registry.register(logger, run_id, "stewart-fk", "champion")
    run_command(register_command.main, monkeypatch, f"run={run_id}", "alias=candidate", *store[1:2])
    assert "version 2: models:/stewart-fk@candidate" in capsys.readouterr().out
    client = mlflow.MlflowClient(logger.uri)
    assert str(client.get_model_version_by_alias("stewart-fk", "champion").version) == str(first.version) == "1"
    assert source_run(logger, "models:/stewart-fk@candidate") == source_run(logger, "models:/stewart-fk/1") == run_id
    x = 1.0 + np.zeros((1, 5, 6))
    by_uri = LearnedFK.load("models:/stewart-fk@champion", logger).predict(x, 0 * x, 0 * x)
    np.testing.assert_array_equal(by_uri[0], LearnedFK.load(run_id, logger).predict(x, 0 * x, 0 * x)[0])


def test_a_missing_registered_model_or_a_run_without_a_model_is_named(trained):
    _, logger, _ = trained
    with pytest.raises(LookupError, match="no registered model models:/nowhere@champion"):
        source_run(logger, "models:/nowhere@champion")
    bare = mlflow.MlflowClient(logger.uri).create_run(experiment_id(logger)).info.run_id
    with pytest.raises(LookupError, match=f"run {bare} has no MLflow model"):
        registry.register(logger, bare, "stewart-fk", None)
