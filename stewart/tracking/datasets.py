"""Logging a dataset as an MLflow run input, safe when several workers log the same dataset at once.

MLflow's SQL store selects the experiment's datasets, then inserts the missing ones, with no lock in between
(``SqlAlchemyStore._log_inputs_impl``): two runs that log one new dataset at the same moment both insert it,
and one fails on the unique key (experiment, name, digest), on sqlite and PostgreSQL alike. Its session is
rolled back whole, so logging again finds the row the other worker inserted and only links it to this run.
"""

from __future__ import annotations

import random
import time
from collections.abc import Mapping

import mlflow
from mlflow.data.dataset import Dataset
from mlflow.exceptions import MlflowException

ATTEMPTS = 8  # each after a random wait of up to 10 ms × 2^attempt: about 2.5 s in all, far beyond any race
# What the stores say when an insert loses the race on a unique key.
DUPLICATE_KEY = ("UNIQUE constraint failed", "duplicate key value violates unique constraint")


def log_input(dataset: Dataset, context: str, tags: Mapping[str, str] | None = None) -> None:
    """Log `dataset` as an input of the active run; already logged by another run is not an error."""
    for attempt in range(ATTEMPTS):
        try:
            mlflow.log_input(dataset, context=context, tags=dict(tags or {}))
            return
        except MlflowException as error:
            if attempt == ATTEMPTS - 1 or not any(text in str(error) for text in DUPLICATE_KEY):
                raise
            time.sleep(random.uniform(0.0, 0.01 * 2**attempt))  # apart, so the retries do not collide again
