"""`experiment=rate_gate`: the bank fitted per family, the gate trained with Lightning on fresh noise each epoch,
the estimator logged to its MLflow run, where stewart-fk and the solvers find it."""

import dataclasses

import mlflow
import numpy as np
import pytest
import torch
from torch.utils.data import DataLoader

from stewart.config.compose import compose
from stewart.config.schemas import RunSpec
from stewart.core._jit.rate_gate import STATISTICS
from stewart.core.rate_gate import RateGate
from stewart.core.rate_gate_parts import memory_taus
from stewart.data.dataset import build_dataset
from stewart.model.rate_gate import Correction, MemoryGate, RecurrentGate
from stewart.solvers import rate_scores
from stewart.solvers.learned_filter import LearnedFilterFK
from stewart.tracking.spec import LoggerSpec
from stewart.training import rate_gate as training
from stewart.training.correction import CorrectionBatches, train_correction
from stewart.training.train import train

TINY = [
    "experiment=rate_gate",
    "data.n_trajectories=60",
    "data.n_steps=120",
    "trainer.max_epochs=2",
    "trainer.max_steps=6",
    "trainer.val_every_n_steps=3",
    "data.batch_size=256",
    "model.bank_windows=[9,21]",  # windows that fit 120 steps
    "model.correction_window=12",  # within the tiny bank's longest window
    "model.correction_steps=20",
]


@pytest.fixture
def tiny_bank(monkeypatch):
    """A growing SG that fits 120 steps, and no suite scores (tests/solvers scores a suite)."""
    monkeypatch.setattr(training, "GROWING_SG", ((21, 2, 5),))
    monkeypatch.setattr(rate_scores, "SUITES", ())


@pytest.mark.parametrize(
    ("ages", "chunk"), [(False, "null"), (True, "null"), (False, 25)],
    ids=["memory alone", "with its ages", "its epochs in chunks"],
)  # fmt: skip
def test_a_rate_gate_run_logs_an_estimator_with_a_member_a_family_and_window_and_a_trained_gate(
    store, tiny_bank, ages, chunk
):
    cfg = compose([*TINY, f"model.ages={ages}", f"model.epoch_chunk={chunk}", *store])
    train(cfg)
    run = mlflow.search_runs(experiment_names=["stewart"]).iloc[0]
    fk = LearnedFilterFK.load(str(run.run_id), LoggerSpec.from_config(cfg.logger))
    estimator = fk.filter
    assert isinstance(estimator, RateGate)
    assert (estimator.gate_kind, estimator.memory_kind, estimator.ages) == ("memory", "fixed", ages)
    assert estimator.n_ages == (sum(len(s.taus) for s in STATISTICS) if ages else 0)
    families = list(cfg.trajectory.members)
    assert estimator.members == (*(f"{f}/{n}" for f in families for n in (9, 21)), "savgol2/21")
    assert estimator.meta["resolution_um"] == 10.0
    assert np.abs(estimator.gate["w3"]).max() > 0  # moved from the even blend it starts at
    assert estimator.correction_window == 12
    assert np.abs(estimator.gate["c_w3"]).max() > 0  # and the correction from the nothing it starts at
    assert run["metrics.model/parameters"] > estimator.taps.size
    client = mlflow.tracking.MlflowClient()
    assert len(client.get_metric_history(str(run.run_id), "train/loss")) == 2  # an epoch each, the noise fresh in each
    assert [m.step for m in client.get_metric_history(str(run.run_id), "correction/loss")] == [20]  # its last step
    ranked = client.get_metric_history(str(run.run_id), "train/rank_loss")
    assert len(ranked) == 1  # the first epoch's 3 steps, half the 6, learn the ranks too; the second's do not


def test_switching_motion_added_to_the_mixture_trains_the_gate_and_adds_no_fir_of_its_own(store, tiny_bank):
    switching = ["+trajectory@trajectory.members.switching=switching", "++trajectory.weights.switching=1.0"]
    cfg = compose([*TINY, *switching, *store])
    train(cfg)
    run = mlflow.search_runs(experiment_names=["stewart"]).iloc[0]
    estimator = LearnedFilterFK.load(str(run.run_id), LoggerSpec.from_config(cfg.logger)).filter
    families = [f for f in cfg.trajectory.members if f != "switching"]  # its motion is the others'
    assert "switching" in cfg.trajectory.members
    assert estimator.members == (*(f"{f}/{n}" for f in families for n in (9, 21)), "savgol2/21")


def test_a_correction_that_would_train_for_no_step_is_refused_before_the_run_starts(store, tiny_bank):
    cfg = compose([*TINY, "model.correction_steps=0", *store])
    with pytest.raises(ValueError, match=r"model\.correction_steps must be an integer ≥ 1, got 0"):
        train(cfg)
    client = mlflow.tracking.MlflowClient(LoggerSpec.from_config(cfg.logger).uri)
    assert not client.search_runs([e.experiment_id for e in client.search_experiments()])


def test_a_rate_gate_needs_a_mixture_of_families(store, tiny_bank):
    with pytest.raises(ValueError, match="model=rate_gate trains on a mixture of families, got trajectory=sine"):
        train(compose([*TINY, "trajectory=sine", *store]))


def _trained_twin(gate_class, rng, recurrent: bool, statistics: str | None = None, ages: bool = False):
    """A random bank with `gate_class`'s random gate in torch over the fixed memory `statistics` (a recurrent
    gate's one step by default), reading its ages if `ages`, and the same gate as the compiled estimator."""
    torch.manual_seed(0)
    lengths = np.array([5, 9, 17])
    memory_kind = statistics or ("step" if recurrent else "fixed")
    taus = memory_taus(memory_kind, 0.02, training.GATE_EVERY)
    k, stats = len(lengths), sum(len(t) for t in taus.values())
    net = gate_class(k, stats, 8, rng.normal(size=(6, k * stats)), rng.uniform(0.5, 2, (6, k * stats)), ages)
    for parameter in net.parameters():
        torch.nn.init.normal_(parameter, std=0.5)
    taps = rng.normal(size=(2, 6, lengths.sum())) * 0.1
    names = tuple(f"m/{n}" for n in lengths)
    kinds = {"gate_kind": gate_class.kind, "memory_kind": memory_kind, "ages": ages}
    estimator = RateGate(0.02, lengths, taps, taus, names, net.arrays(), training.GATE_EVERY, **kinds)
    return net, estimator


def _poses(rng, n: int = 3, steps: int = 200) -> np.ndarray:
    t = np.arange(steps) * 0.02
    return 0.05 * np.sin(2 * np.pi * rng.uniform(0.2, 2.0, (n, 1, 6)) * t[:, None]) + rng.normal(0, 1e-5, (n, steps, 6))


@pytest.mark.parametrize(
    ("recurrent", "statistics", "ages"),
    [(False, "fixed", False), (True, "step", False), (True, "fixed", False), (False, "fixed", True),
     (True, "step", True)],
    ids=["memory", "recurrent", "recurrent over the fixed memory", "memory with its ages", "recurrent with its ages"],
)  # fmt: skip
def test_the_gate_trained_in_torch_is_the_gate_the_stream_runs(rng, recurrent, statistics, ages):
    net, estimator = _trained_twin(RecurrentGate if recurrent else MemoryGate, rng, recurrent, statistics, ages)
    assert estimator.n_stats == (sum(len(s.taus) for s in STATISTICS) if statistics == "fixed" else len(STATISTICS))
    assert estimator.n_ages == (estimator.n_stats if ages else 0)
    poses = _poses(rng)
    truth = np.zeros((*poses.shape[:2], 18))
    first = int(estimator.ready.min()) - 1  # the gate's first step
    packed, _, _ = training.gate_steps(estimator, poses, truth, np.ones((3, 12)), first)
    with torch.no_grad():
        x = torch.from_numpy(packed)
        ours = (net(x.view(3, -1, x.shape[-1])) if recurrent else net(x)).double().numpy().reshape(3, -1, 12)
    rate, accel = estimator.apply(poses)
    steps = np.arange(first, 200)[(np.arange(first, 200) + 1) % training.GATE_EVERY == 0]
    stream = np.concatenate([rate, accel], axis=-1)[:, steps]
    np.testing.assert_allclose(ours, stream, rtol=2e-4, atol=1e-5 * np.abs(stream).max())


def test_an_epochs_gate_steps_are_dropped_before_the_next_epochs_are_built(rng, tmp_path):
    """The trainer still holds the spent epoch's loader when it asks for the next: at full scale, gigabytes."""
    spec = RunSpec.from_config(compose([*TINY, "data.n_trajectories=20", f"data.cache_dir={tmp_path}"]))
    dataset = build_dataset(spec.platform, spec.trajectory, spec.data, spec.seed)
    _, bank = _trained_twin(MemoryGate, rng, recurrent=False)
    data = training.GateData(spec, dataset, bank, np.ones((len(spec.trajectory.members), 12)), first=20)
    spent = data.train_dataloader()
    held = len(spent.dataset)
    fresh = data.train_dataloader()
    assert held > 0
    assert len(fresh.dataset) == held
    assert len(spent.dataset) == 0
    assert spent.dataset.packed.shape[1:] == fresh.dataset.packed.shape[1:]


@pytest.mark.parametrize("sequences", [False, True], ids=["steps", "sequences"])
def test_an_epoch_built_a_chunk_of_trajectories_at_a_time_serves_each_item_once_as_the_whole_epoch_holds_it(
    rng, sequences
):
    _, bank = _trained_twin(MemoryGate, rng, recurrent=False)
    poses = _poses(rng, n=7, steps=80)
    truth, scale = rng.normal(size=(7, 80, 18)), rng.uniform(0.5, 2.0, (7, 12))
    whole = training.packed_steps(bank, poses, truth, scale, 4, sequences)
    chunked = training.ChunkedGateSteps(bank, poses, truth, scale, 4, sequences, chunk=3, batch_size=5)
    batches = list(chunked)
    assert len(batches) == len(chunked)
    assert max(len(batch[0]) for batch in batches) <= 5
    served = torch.cat([torch.cat([part.flatten(1).float() for part in batch], 1) for batch in batches])
    held = torch.cat([part.flatten(1).float() for part in whole[list(range(len(whole)))]], 1)
    assert served.shape == held.shape  # every item once, each with its target, its scale and its own ranks
    by_item = lambda rows: rows[np.lexsort(rows.numpy().T[::-1])]  # noqa: E731  # the items in one order
    torch.testing.assert_close(by_item(served), by_item(held), rtol=0, atol=0)
    chunked.release()
    assert list(chunked) == []


def test_one_chunk_that_holds_every_trajectory_serves_the_whole_epochs_batches_in_their_order(rng):
    _, bank = _trained_twin(MemoryGate, rng, recurrent=False)
    poses = _poses(rng, n=4, steps=80)
    truth, scale = rng.normal(size=(4, 80, 18)), rng.uniform(0.5, 2.0, (4, 12))
    torch.manual_seed(3)
    whole = list(training.batch_loader(training.packed_steps(bank, poses, truth, scale, 4, False), 5, True))
    torch.manual_seed(3)
    steps = training.ChunkedGateSteps(bank, poses, truth, scale, 4, False, chunk=4, batch_size=5)
    chunked = list(DataLoader(steps, batch_size=None))  # as the training loader serves it
    assert len(chunked) == len(whole)
    for ours, theirs in zip(chunked, whole, strict=True):
        for a, b in zip(ours, theirs, strict=True):
            torch.testing.assert_close(a, b, rtol=0, atol=0)


def test_an_epoch_in_chunks_is_what_the_training_loader_serves_with_model_epoch_chunk(rng, tmp_path):
    spec = RunSpec.from_config(
        compose([*TINY, "data.n_trajectories=20", "model.epoch_chunk=4", f"data.cache_dir={tmp_path}"])
    )
    dataset = build_dataset(spec.platform, spec.trajectory, spec.data, spec.seed)
    _, bank = _trained_twin(MemoryGate, rng, recurrent=False)
    data = training.GateData(spec, dataset, bank, np.ones((len(spec.trajectory.members), 12)), first=20)
    assert isinstance(data.train_dataloader().dataset, training.ChunkedGateSteps)
    assert isinstance(data.val_dataloader().dataset, training.GateSteps)  # validation's, fixed, is built once


def test_a_sequences_member_ranks_are_the_log_mean_square_of_its_error_over_the_scale_where_it_is_full(rng):
    _, estimator = _trained_twin(MemoryGate, rng, recurrent=False)
    poses = _poses(rng, steps=60)
    truth = rng.normal(size=(*poses.shape[:2], 18))
    scale = rng.uniform(0.5, 2.0, (3, 12))
    first = 4
    _, targets, ranks = training.gate_steps(estimator, poses, truth, scale, first)
    rate, accel = (estimator.taps[o] for o in (0, 1))
    steps = [t for t in range(first, 60) if (t + 1) % training.GATE_EVERY == 0]
    for k, (start, length) in enumerate(zip(estimator.starts, estimator.lengths, strict=True)):
        for n in range(3):
            errors = []
            for t in (t for t in steps if t + 1 >= length):  # the member full: its FIR over the offsets from the newest
                window = (poses[n, t + 1 - length : t + 1] - poses[n, t]).T  # (6, L), oldest first
                estimate = [
                    (rate[:, start : start + length] * window).sum(1),
                    (accel[:, start : start + length] * window).sum(1),
                ]
                errors.append(((np.concatenate(estimate) - truth[n, t, 6:18]) / scale[n]) ** 2)
            expected = np.log(np.mean(errors, axis=0)).reshape(2, 6)
            np.testing.assert_allclose(ranks[n, k], expected, rtol=1e-5)
    np.testing.assert_array_equal(targets.reshape(3, -1, 12), truth[:, steps, 6:18])


def test_a_member_never_full_has_no_rank(rng):
    _, estimator = _trained_twin(MemoryGate, rng, recurrent=False)  # windows 5, 9, 17
    poses = _poses(rng, steps=12)
    _, _, ranks = training.gate_steps(estimator, poses, np.zeros((3, 12, 18)), np.ones((3, 12)), 4)
    assert np.isinf(ranks[:, 2]).all()
    assert np.isfinite(ranks[:, :2]).all()


def _random_correction(rng, window: int) -> Correction:
    mean, std = rng.normal(size=(6, window + 1)) * 1e-3, rng.uniform(0.01, 0.1, (6, window + 1))
    corrector = Correction(window, 6, mean, std, np.full((2, 6), 0.1))
    for parameter in corrector.parameters():
        torch.nn.init.normal_(parameter, std=0.5)
    return corrector


def test_the_correction_trained_in_torch_is_the_correction_the_stream_adds_from_its_windows_last_pose(rng):
    _, bare = _trained_twin(MemoryGate, rng, recurrent=False)
    window, poses = 12, _poses(rng)
    corrector = _random_correction(rng, window)
    corrected = dataclasses.replace(bare, gate=bare.gate | corrector.arrays())
    gated, stream = (np.concatenate(e.apply(poses), axis=-1) for e in (bare, corrected))
    np.testing.assert_array_equal(stream[:, : window - 1], gated[:, : window - 1])  # nothing before
    batches = CorrectionBatches(poses, gated, np.zeros((*poses.shape[:2], 12)), np.ones((3, 12)), window)
    inputs, offsets, _, _ = batches[list(range(len(batches)))]
    with torch.no_grad():
        ours = corrector(inputs, offsets, torch.ones(len(inputs))).double().numpy().reshape(3, -1, 12)
    expected = stream[:, window - 1 :]
    np.testing.assert_allclose(ours, expected, rtol=2e-4, atol=1e-5 * np.abs(expected).max())


def test_the_correction_trained_on_its_own_brings_the_bare_gates_error_down(rng):
    _, bare = _trained_twin(MemoryGate, rng, recurrent=False)
    poses = _poses(rng, n=8)
    t = np.arange(poses.shape[1]) * 0.02
    truth = np.zeros((*poses.shape[:2], 18))
    truth[..., 6:18] = np.sin(t)[None, :, None] * 0.01  # a target the bare gate knows nothing of
    spec = RunSpec.from_config(compose([*TINY, "model.correction_window=12", "model.correction_steps=300"]))
    scale = np.ones((8, 12))
    gated = np.concatenate(bare.apply(poses), axis=-1)
    correction = train_correction(spec, bare, poses, truth, scale, 25)
    corrected = dataclasses.replace(bare, gate=bare.gate | correction.arrays())
    after = np.concatenate(corrected.apply(poses), axis=-1)
    target = truth[:, 25:, 6:18]
    assert np.mean((after[:, 25:] - target) ** 2) < 0.5 * np.mean((gated[:, 25:] - target) ** 2)


@pytest.mark.parametrize("statistics", ["step", "fixed"])
def test_a_recurrent_rate_gate_run_logs_a_gru_gate_over_its_memory_that_the_stream_runs(store, tiny_bank, statistics):
    cfg = compose([*TINY, "experiment=rate_gate_gru", f"model.memory={statistics}", "data.batch_size=4", *store])
    train(cfg)
    run = mlflow.search_runs(experiment_names=["stewart"]).iloc[0]
    estimator = LearnedFilterFK.load(str(run.run_id), LoggerSpec.from_config(cfg.logger)).filter
    assert estimator.gate_kind == "recurrent"
    step = (training.GATE_EVERY * 0.02,)
    expected = {s.name: s.taus if statistics == "fixed" else step for s in STATISTICS}
    assert (estimator.memory_kind, estimator.taus) == (statistics, expected)
    assert np.abs(estimator.gate["w3"]).max() > 0
    assert run["params.model.name"] == "rate_gate_gru"
