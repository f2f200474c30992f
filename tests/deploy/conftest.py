"""Fixtures and helpers shared by the tests of this folder."""

import mlflow
import pytest

from stewart.config.compose import compose
from stewart.tracking.spec import LoggerSpec
from stewart.training.train import train
from tests.conftest import copy_of


@pytest.fixture(scope="module")
def trained(tmp_path_factory, blank_store):
    """A smoke run in a fresh store: (overrides, logger, run id)."""
    root = tmp_path_factory.mktemp("registry")
    store = [
        "experiment=smoke",
        f"logger.tracking_uri={copy_of(blank_store, root / 'mlflow.db')}",
        f"logger.artifact_location={root / 'artifacts'}",
        f"data.cache_dir={root / 'cache'}",
    ]
    train(compose(store))
    return store, LoggerSpec.from_config(compose(store).logger), mlflow.last_active_run().info.run_id
