"""`experiment=rate_gate`: the bank fitted per family, the gate trained with Lightning on fresh noise each epoch,
the estimator logged to its MLflow run, where stewart-fk and the solvers find it."""

import mlflow
import numpy as np
import pytest
import torch

from stewart.config.compose import compose
from stewart.core.rate_gate import RateGate
from stewart.model.rate_gate import Correction, MemoryGate, RecurrentGate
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
    "model.correction_window=12",  # within the tiny bank's longest window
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
    assert estimator.correction_window == 12
    assert np.abs(estimator.gate["c_w3"]).max() > 0  # and the correction from the nothing it starts at
    assert run["metrics.model/parameters"] > estimator.taps.size
    history = mlflow.tracking.MlflowClient().get_metric_history(str(run.run_id), "train/loss")
    assert len(history) == 2  # an epoch each, the noise fresh in each


def test_a_rate_gate_needs_a_mixture_of_families(store, tiny_bank):
    with pytest.raises(ValueError, match="model=rate_gate trains on a mixture of families, got trajectory=sine"):
        train(compose([*TINY, "trajectory=sine", *store]))


def _trained_twin(gate_class, rng, recurrent: bool, correction: int):
    """A random bank with `gate_class`'s random gate in torch (with a random correction over `correction` poses,
    0: none), and the same gate as the compiled estimator."""
    torch.manual_seed(0)
    lengths = np.array([5, 9, 17])
    memory = training.gate_memory(0.02, recurrent)
    k, stats = len(lengths), len(memory["tau_accel"]) + len(memory["tau_residual"])
    corrector = None
    if correction:
        mean, std = rng.normal(size=(6, correction + 1)) * 1e-3, rng.uniform(0.01, 0.1, (6, correction + 1))
        corrector = Correction(correction, 6, mean, std, np.full((2, 6), 0.1))
    net = gate_class(k, stats, 8, rng.normal(size=(6, k * stats)), rng.uniform(0.5, 2, (6, k * stats)), corrector)
    for parameter in net.parameters():
        torch.nn.init.normal_(parameter, std=0.5)
    taps = rng.normal(size=(2, 6, lengths.sum())) * 0.1
    names = tuple(f"m/{n}" for n in lengths)
    return net, RateGate(0.02, lengths, taps, **memory, members=names, gate=net.arrays(), growing=())


@pytest.mark.parametrize("correction", [0, 12], ids=["bare", "corrected"])
@pytest.mark.parametrize("recurrent", [False, True], ids=["memory", "recurrent"])
def test_the_gate_trained_in_torch_is_the_gate_the_stream_runs(rng, recurrent, correction):
    net, estimator = _trained_twin(RecurrentGate if recurrent else MemoryGate, rng, recurrent, correction)
    assert estimator.correction_window == correction
    t = np.arange(200) * 0.02
    poses = 0.05 * np.sin(2 * np.pi * rng.uniform(0.2, 2.0, (3, 1, 6)) * t[:, None]) + rng.normal(0, 1e-5, (3, 200, 6))
    truth = np.zeros((*poses.shape[:2], 18))
    first = int(estimator.ready.min()) - 1  # the gate's first step
    packed, _ = training.gate_steps(estimator, poses, truth, first, correction)
    with torch.no_grad():
        x = torch.from_numpy(packed)
        ours = (net(x.view(3, -1, x.shape[-1])) if recurrent else net(x)).double().numpy().reshape(3, -1, 12)
    rate, accel = estimator.apply(poses)
    steps = np.arange(first, 200)[(np.arange(first, 200) + 1) % training.GATE_EVERY == 0]
    stream = np.concatenate([rate, accel], axis=-1)[:, steps]
    np.testing.assert_allclose(ours, stream, rtol=2e-4, atol=1e-5 * np.abs(stream).max())


def test_a_recurrent_rate_gate_run_logs_a_gru_gate_that_the_stream_runs(store, tiny_bank):
    cfg = compose([*TINY, "experiment=rate_gate_gru", "data.batch_size=4", *store])
    train(cfg)
    run = mlflow.search_runs(experiment_names=["stewart"]).iloc[0]
    estimator = LearnedFilterFK.load(str(run.run_id), LoggerSpec.from_config(cfg.logger)).filter
    assert estimator.gate_kind == "recurrent"
    assert estimator.tau_accel == estimator.tau_residual == (training.GATE_EVERY * 0.02,)
    assert np.abs(estimator.gate["w3"]).max() > 0
    assert run["params.model.name"] == "rate_gate_gru"
