"""`experiment=rate_gate`: the bank fitted per family, the gate trained with Lightning on fresh noise each epoch,
the estimator logged to its MLflow run, where stewart-fk and the solvers find it."""

import mlflow
import numpy as np
import pytest

from stewart.config.compose import compose
from stewart.core.rate_gate import RateGate
from stewart.solvers import rate_scores
from stewart.solvers.learned_filter import LearnedFilterFK
from stewart.tracking.spec import LoggerSpec
from stewart.training import rate_gate as training
from stewart.training.train import train

TINY = [
    "experiment=rate_gate",
    "data.n_trajectories=60",
    "data.n_steps=120",
    "trainer.max_epochs=2",
    "trainer.max_steps=6",
    "trainer.val_every_n_steps=3",
    "data.batch_size=256",
]


@pytest.fixture
def tiny_bank(monkeypatch):
    """Windows that fit 120 steps, and no suite scores (tests/solvers scores a suite)."""
    monkeypatch.setattr(training, "BANK_WINDOWS", (9, 21))
    monkeypatch.setattr(training, "GROWING_SG", ((21, 2, 5),))
    monkeypatch.setattr(rate_scores, "SUITES", ())


def test_a_rate_gate_run_logs_an_estimator_with_a_member_a_family_and_window_and_a_trained_gate(store, tiny_bank):
    cfg = compose([*TINY, *store])
    train(cfg)
    run = mlflow.search_runs(experiment_names=["stewart"]).iloc[0]
    fk = LearnedFilterFK.load(str(run.run_id), LoggerSpec.from_config(cfg.logger))
    estimator = fk.filter
    assert isinstance(estimator, RateGate)
    families = list(cfg.trajectory.members)
    assert estimator.members == (*(f"{f}/{n}" for f in families for n in (9, 21)), "savgol2/21")
    assert estimator.meta["resolution_um"] == 10.0
    assert np.abs(estimator.gate["w3"]).max() > 0  # moved from the even blend it starts at
    assert run["metrics.model/parameters"] > estimator.taps.size
    history = mlflow.tracking.MlflowClient().get_metric_history(str(run.run_id), "train/loss")
    assert len(history) == 2  # an epoch each, the noise fresh in each


def test_a_rate_gate_needs_a_mixture_of_families(store, tiny_bank):
    with pytest.raises(ValueError, match="model=rate_gate trains on a mixture of families, got trajectory=sine"):
        train(compose([*TINY, "trajectory=sine", *store]))
