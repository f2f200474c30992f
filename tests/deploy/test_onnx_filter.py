"""The ONNX filter step: equal to the stream's step once the window is full, the window carried as state."""

import dataclasses

import numpy as np
import pytest
import torch

pytest.importorskip("onnxruntime", reason="the onnx extra is not installed: pip install -e .[onnx]")

from stewart.commands import export as export_command
from stewart.core.kinematics import inverse_kinematics
from stewart.core.window_filter import FIRFilter
from stewart.deploy.onnx_filter import OnnxFilterStepper, export_filter_onnx
from stewart.model.pose_filters import GatedFIRBank, GatedFIRFilter, PoseLSTM, PoseLSTMFilter, bank_lengths
from stewart.solvers.learned_filter import LearnedFilterFK
from tests.conftest import run_command

WINDOW, STEPS, DT = 21, 60, 0.02


def fir(rng) -> FIRFilter:
    weights = {"rate_weights": rng.normal(size=(6, WINDOW)) / DT, "accel_weights": rng.normal(size=(6, WINDOW)) / DT**2}
    return FIRFilter(DT, 9, 3, **weights)


def gated(rng) -> GatedFIRFilter:
    lengths = bank_lengths(WINDOW, 2)
    members = [rng.normal(size=(2, 6, n)) / DT**2 for n in lengths]
    net = GatedFIRBank(lengths, rng.uniform(1.0, 10.0, 12), hidden=8, layers=1, weights=members)
    torch.nn.init.normal_(net.gate[-1].weight)
    return GatedFIRFilter(DT, 9, 3, net=net.double().eval(), hidden=8, layers=1, activation="silu")


@pytest.mark.parametrize("make", [fir, gated])
def test_the_onnx_step_equals_the_streams_step_once_the_window_is_full(make, platform, rng, tmp_path):
    fir = make(rng)
    manifest = export_filter_onnx(fir, tmp_path / "f", "test")
    assert manifest.name == "filter.json"
    t = (np.arange(STEPS) * DT)[:, None]
    poses = platform.home_pose + 0.01 * np.sin(2 * np.pi * 0.3 * t + np.arange(6))
    stream = LearnedFilterFK(platform, fir).stream(poses[0])
    onnx = OnnxFilterStepper(tmp_path / "f")
    for k, target in enumerate(poses):
        pose, rate, accel = stream.step(inverse_kinematics(platform, target))
        onnx_rate, onnx_accel = onnx.step(pose)
        if not stream.warming_up:
            np.testing.assert_allclose(onnx_rate, rate, rtol=1e-5, atol=1e-9, err_msg=f"step {k}")
            np.testing.assert_allclose(onnx_accel, accel, rtol=1e-5, atol=1e-9, err_msg=f"step {k}")
    assert k == STEPS - 1


def test_stewart_export_writes_a_saved_filters_step(platform, rng, tmp_path, monkeypatch, capsys):
    fir = FIRFilter(DT, 9, 3, rate_weights=rng.normal(size=(6, WINDOW)), accel_weights=rng.normal(size=(6, WINDOW)))
    path = LearnedFilterFK(platform, fir).save(tmp_path / "filter.npz")
    run_command(export_command.main, monkeypatch, f"run={path}", f"out={tmp_path / 'out'}")
    assert "wrote filter.json, filter_step.onnx" in capsys.readouterr().out


def test_a_filter_with_no_window_is_not_exported_as_a_window_step(rng, tmp_path):
    lstm = PoseLSTMFilter(DT, PoseLSTM(np.ones(6), np.ones(12), hidden=4, layers=1).double(), hidden=4, layers=1)
    with pytest.raises(ValueError, match="a pose_lstm filter has no window to export"):
        export_filter_onnx(lstm, tmp_path / "f", "test")
    assert not (tmp_path / "f").exists()


@pytest.mark.parametrize("growing", [((1, 3, 6),), ()], ids=["a growing member", "none growing"])
@pytest.mark.parametrize("ages", [False, True], ids=["memory alone", "with its ages"])
@pytest.mark.parametrize("correction", [0, 12], ids=["bare", "corrected"])
@pytest.mark.parametrize("recurrent", [False, True], ids=["memory", "recurrent"])
def test_the_rate_estimators_onnx_step_equals_its_stream_step_from_the_first_pose_on(
    rng, tmp_path, recurrent, correction, ages, growing
):
    from stewart.core.rate_gate_parts import savgol_taps
    from stewart.deploy.onnx_rate_gate import OnnxRateGateStepper, export_rate_gate_onnx
    from tests.core.test_rate_gate import motion, random_gate

    gate = random_gate(rng, lengths=(9, 15, 21), every=3, recurrent=recurrent, correction=correction, ages=ages)
    sg_taps = savgol_taps(15, 3, DT)
    taps = np.concatenate([gate.taps[..., :9], sg_taps, gate.taps[..., 24:]], axis=-1)
    grown = dataclasses.replace(gate, taps=taps, growing=growing)
    manifest = export_rate_gate_onnx(grown, tmp_path / "g", "test")
    assert manifest.name == "rate_gate.json"
    stream, onnx = grown.stepper(), OnnxRateGateStepper(tmp_path / "g")
    assert ("hidden" in onnx.state) == recurrent
    for k, pose in enumerate(motion(rng, n=1, steps=80)[0]):
        for ours, theirs in zip(onnx.step(pose), stream.push(pose), strict=True):
            np.testing.assert_allclose(ours, theirs, rtol=1e-9, atol=1e-9, err_msg=f"step {k}")


def test_stewart_export_writes_a_saved_rate_estimators_step_with_its_memory_as_state(
    platform, rng, tmp_path, monkeypatch, capsys
):
    from tests.core.test_rate_gate import random_gate

    path = LearnedFilterFK(platform, random_gate(rng)).save(tmp_path / "rate_gate.npz")
    run_command(export_command.main, monkeypatch, f"run={path}", f"out={tmp_path / 'out'}")
    assert "wrote rate_gate.json, rate_gate_step.onnx" in capsys.readouterr().out


def test_the_shipped_estimators_onnx_step_holds_its_bank_not_a_table_a_member_and_window_squared(tmp_path):
    from stewart.core.rate_gate import RateGate
    from stewart.deploy.onnx_rate_gate import export_rate_gate_onnx
    from stewart.deploy.shipped import shipped_path

    shipped = shipped_path(10.0)
    export_rate_gate_onnx(RateGate.read(shipped), tmp_path / "g", "test")
    # a dense growth table for every member over every pose count would be 44 x 501 x 501 x 12 float64 (1 GB)
    assert (tmp_path / "g" / "rate_gate_step.onnx").stat().st_size < 10 * shipped.stat().st_size
