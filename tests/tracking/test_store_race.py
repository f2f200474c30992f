"""Jobs that start at once on a fresh sqlite store (a --multirun on the joblib launcher, say): one builds the
store and the experiment, the others wait and find them, and none fails on the race."""

import os

import pytest

from stewart.tracking.spec import LoggerSpec
from stewart.tracking.store import experiment_id
from tests.tracking.conftest import released_at_a_barrier

WORKERS, ROUNDS = 4, 3


def worker(folder: str, barrier, failures, ids) -> None:
    """Each round, at the barrier with the others, ask a fresh store of that round for the experiment."""
    for k in range(ROUNDS):
        spec = LoggerSpec(tracking_uri=f"sqlite:///{folder}/round{k}.db", artifact_location=folder, experiment_name="x")
        barrier.wait(timeout=60)
        try:
            ids.append((k, experiment_id(spec)))
        except Exception as error:
            failures.append(f"{os.getpid()} round {k}: {type(error).__name__}: {error}")


@pytest.mark.slow
def test_workers_released_at_once_on_a_fresh_store_all_find_one_experiment(tmp_path):
    failures, ids = released_at_a_barrier(worker, WORKERS, str(tmp_path))
    assert failures == []
    for k in range(ROUNDS):
        assert len({found for round_, found in ids if round_ == k}) == 1  # one experiment a store
    assert len(ids) == WORKERS * ROUNDS
