"""Learned pose filters: causal, an untrained gate blends its FIRs evenly, the LSTM's stream is its batch, and a
saved filter reads back as it was."""

import numpy as np
import pytest
import torch

from stewart.core.npz import write_npz
from stewart.core.window_filter import FORMAT_VERSION, FIRFilter
from stewart.model.pose_filters import (
    GatedFIRBank,
    GatedFIRFilter,
    PoseLSTM,
    PoseLSTMFilter,
    bank_lengths,
    increments,
    read_pose_filter,
)

DT, STEPS, WINDOW = 0.02, 80, 20


def gated(rng, trained_gate: bool = True) -> GatedFIRFilter:
    lengths = bank_lengths(WINDOW, 3)
    members = [rng.normal(size=(2, 6, n)) for n in lengths]
    net = GatedFIRBank(lengths, rng.uniform(0.5, 2.0, 12), hidden=8, layers=1, weights=members)
    if trained_gate:
        torch.nn.init.normal_(net.gate[-1].weight)
    return GatedFIRFilter(DT, 9, 3, net=net.double().eval(), hidden=8, layers=1, activation="silu")


def lstm(rng) -> PoseLSTMFilter:
    torch.manual_seed(0)
    net = PoseLSTM(rng.uniform(1e-4, 1e-3, 6), rng.uniform(0.5, 2.0, 12), hidden=8, layers=2)
    return PoseLSTMFilter(DT, net.double().eval(), hidden=8, layers=2)


@pytest.fixture
def poses(rng):
    return np.cumsum(rng.normal(scale=1e-3, size=(2, STEPS, 6)), axis=1)


def test_bank_lengths_halve_from_the_window_and_stop_at_the_shortest():
    assert bank_lengths(251, 4) == (251, 125, 62, 31)
    assert bank_lengths(20, 4) == (20, 10)


@pytest.mark.parametrize("make", [gated, lstm])
def test_changing_sample_k_changes_no_estimate_before_k(make, rng, poses):
    pose_filter, k = make(rng), 50
    changed = poses.copy()
    changed[:, k] += 1e-3
    for before, after in zip(pose_filter.apply(poses), pose_filter.apply(changed), strict=True):
        np.testing.assert_array_equal(before[:, :k], after[:, :k])
        assert not np.allclose(before[:, k], after[:, k])


def test_an_untrained_gate_blends_its_firs_evenly(rng, poses):
    pose_filter = gated(rng, trained_gate=False)
    members = [
        FIRFilter(DT, 9, 3, rate_weights=w[0].detach().numpy(), accel_weights=w[1].detach().numpy())
        for w in pose_filter.net.members
    ]
    full = slice(WINDOW - 1, None)
    for i, got in enumerate(pose_filter.apply(poses)):
        padded = [
            np.pad(m.rate_weights if i == 0 else m.accel_weights, ((0, 0), (WINDOW - m.window, 0))) for m in members
        ]
        blend = FIRFilter(DT, 9, 3, rate_weights=np.mean(padded, axis=0), accel_weights=np.mean(padded, axis=0))
        np.testing.assert_allclose(got[:, full], blend.apply(poses)[0][:, full], rtol=1e-9, atol=1e-12)


def test_the_lstm_stream_is_its_batch_from_the_first_pose(rng, poses):
    pose_filter = lstm(rng)
    batch = pose_filter.apply(poses[:1])
    stepper = pose_filter.stepper()
    for k in range(STEPS):
        streamed = stepper.push(poses[0, k])
        assert not stepper.warming_up
        for got, whole in zip(streamed, batch, strict=True):
            np.testing.assert_allclose(got, whole[0, k], rtol=1e-9, atol=1e-12)
    np.testing.assert_array_equal(increments(poses)[:, 0], 0.0)


@pytest.mark.parametrize("make", [gated, lstm])
def test_a_saved_filter_reads_back_as_it_was(make, rng, poses, tmp_path):
    pose_filter = make(rng)
    back, meta = read_pose_filter(pose_filter.save(tmp_path / "f.npz", note="x"))
    assert (type(back), back.dt, meta["note"]) == (type(pose_filter), DT, "x")
    for got, want in zip(back.apply(poses), pose_filter.apply(poses), strict=True):
        np.testing.assert_array_equal(got, want)


def test_a_filter_of_unknown_kind_is_named(tmp_path):
    write_npz(tmp_path / "f.npz", {"x": np.zeros(2)}, {"kind": "kalman", "format_version": FORMAT_VERSION})
    with pytest.raises(ValueError, match="unknown kind 'kalman'"):
        read_pose_filter(tmp_path / "f.npz")
