"""The benchmarks run on the composed config: trajectory and data overrides reach what they measure."""

import numpy as np
import pytest
import torch

from stewart.benchmark import benchmark_motion, data_rows, filter_rows, training_rows
from stewart.benchmark import main as benchmark_main
from stewart.settings import RunSpec, compose


def test_trajectory_and_data_overrides_reach_the_benchmark_motion():
    # one fixed frequency, 0.5 Hz, sampled at 0.01 s for 400 steps: 2 periods, so its FFT peak is bin 2
    overrides = ["trajectory.frequency_hz=[0.5,0.5]", "trajectory.attitude_amplitude_deg=[0,2]", "data.dt=0.01"]
    run = RunSpec.from_config(compose(overrides))
    pose, rate, _ = benchmark_motion(run, 0, 2, 400)
    assert pose.shape == rate.shape == (2, 400, 6)
    x = pose[0, :, 0] - pose[0, :, 0].mean()
    assert np.argmax(np.abs(np.fft.rfft(x))) == 2
    # Δt reached the grid too: the rate is the derivative on a 0.01 s step
    np.testing.assert_allclose(np.gradient(pose[0, :, 0], 0.01)[1:-1], rate[0, 1:-1, 0], atol=2e-4)


def test_the_kinematics_benchmark_batches_whole_trajectories_of_data_n_steps(tmp_path, capsys):
    # --batch 100 of 30-step trajectories: 3 trajectories of 29 tracked steps, so 87 (1000 steps would give 100)
    out = tmp_path / "kinematics.md"
    benchmark_main(
        ["kinematics", "--steps", "5", "--batch", "100", "--repeats", "1", "--out", str(out), "data.n_steps=30"]
    )
    text = out.read_text()
    assert "batched NR while tracking, batch 87 |" in text
    assert "data.n_steps=30" in text  # the command, in the provenance header
    assert "batch 87" in capsys.readouterr().out


def test_the_data_benchmark_generates_what_the_overrides_say():
    rows = data_rows(["data=smoke", "data.n_steps=30", "trajectory.frequency_hz=[0.03,0.04]"])
    assert rows[0].measurement == "generate 12 trajectories × 30 steps, storage memory"
    assert 0 < rows[2].value <= 1  # acceptance


def test_the_filter_benchmark_sets_a_tuned_filter_far_below_differencing():
    run = RunSpec.from_config(compose(["sensor=encoder", "data.n_steps=300"]))
    rows = {row.measurement: row for row in filter_rows(run, [10.0], n=3)}
    differenced = rows["NR + backward differences, 10 µm"].value
    filtered = rows["NR + causal Savitzky-Golay, 10 µm"]
    assert filtered.value < differenced / 10
    assert "window" in filtered.reference
    assert 1 < rows["NR position error, 10 µm encoder"].value < 20  # µm: NR on 10 µm counts
    with pytest.raises(ValueError, match="sensor: the filter benchmark reads lengths with an encoder"):
        filter_rows(RunSpec.from_config(compose(["data.n_steps=300"])), [10.0], n=3)


def test_the_training_benchmark_times_epochs_on_the_cpu_and_says_when_there_is_no_gpu(tmp_path):
    rows = training_rows(["experiment=smoke", f"data.cache_dir={tmp_path}"], epochs=2)
    assert rows[0].measurement == "median epoch on the CPU"
    assert rows[0].value > 0
    assert rows[0].reference == "experiment=smoke, 2 epochs"
    if not torch.cuda.is_available():
        assert (rows[-1].reference, np.isnan(rows[-1].value)) == ("not measured: no GPU", True)
