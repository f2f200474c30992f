"""Hosts that start one sweep at the same moment: one study, one MLflow parent run, each grid point queued
once, and no host fails on the race (MLflow's and Optuna's fresh sqlite files, the parent run, the queue)."""

import os
import uuid

import mlflow
import optuna
import pytest
from optuna.trial import TrialState

from stewart.study.prepare import prepare
from stewart.study.spec import PARENT_RUN_ATTR, SweepSpec
from stewart.study.storage import open_storage
from tests.tracking.conftest import released_at_a_barrier

WORKERS, ROUNDS = 4, 3
SPACE = {"model.hidden_size": [4, 5, 6]}


def host(folder: str, storage: str, barrier, failures, parents) -> None:
    """Each round, at the barrier with the others, prepare that round's study on a fresh MLflow store."""
    for k in range(ROUNDS):
        spec = SweepSpec(f"race{k}", "grid", "val/best_loss", space=SPACE, overrides=("experiment=smoke",))
        store = [f"logger.tracking_uri=sqlite:///{folder}/mlflow{k}.db", f"logger.artifact_location={folder}/a"]
        barrier.wait(timeout=60)
        try:
            parents.append((k, prepare(spec, storage, store).user_attrs[PARENT_RUN_ATTR]))
        except Exception as error:
            failures.append(f"{os.getpid()} round {k}: {type(error).__name__}: {error}")


@pytest.mark.slow
@pytest.mark.parametrize("database", ["sqlite", "postgresql"])
def test_hosts_preparing_one_sweep_at_once_make_one_parent_and_queue_each_point_once(database, tmp_path, request):
    storage = f"sqlite:///{tmp_path / 'optuna.db'}" if database == "sqlite" else request.getfixturevalue("postgres_url")
    tag = uuid.uuid4().hex[:6]  # the PostgreSQL database outlives the test
    folder = tmp_path / tag
    folder.mkdir()
    failures, parents = released_at_a_barrier(host, WORKERS, str(folder), storage)
    assert failures == []
    for k in range(ROUNDS):
        assert len({parent for round_, parent in parents if round_ == k}) == 1  # every host found the one parent
        mlflow.set_tracking_uri(f"sqlite:///{folder}/mlflow{k}.db")
        assert len(mlflow.search_runs(search_all_experiments=True)) == 1  # and no orphan parent was made
        trials = optuna.load_study(study_name=f"race{k}", storage=open_storage(storage)).get_trials()
        assert sorted(t.system_attrs["fixed_params"]["model.hidden_size"] for t in trials) == [4, 5, 6]
        assert {t.state for t in trials} == {TrialState.WAITING}
        if database == "postgresql":
            optuna.delete_study(study_name=f"race{k}", storage=storage)
