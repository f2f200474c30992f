"""Fixtures and helpers shared by the tests of this folder."""

import mlflow
import pytest

from stewart.config.compose import compose
from stewart.tracking.store import LoggerSpec
from stewart.training.train import train


@pytest.fixture(scope="module")
def trained(tmp_path_factory):
    """A smoke run in a fresh store: (overrides, logger, run id)."""
    root = tmp_path_factory.mktemp("registry")
    store = [
        "experiment=smoke",
        f"logger.tracking_uri=sqlite:///{root / 'mlflow.db'}",
        f"logger.artifact_location={root / 'artifacts'}",
        f"data.cache_dir={root / 'cache'}",
    ]
    train(compose(store))
    return store, LoggerSpec.from_config(compose(store).logger), mlflow.last_active_run().info.run_id
