"""The kinematics benchmark runs on the composed config: trajectory and data overrides reach what it measures."""

import numpy as np

from stewart.bench.kinematics import benchmark_motion
from stewart.commands.benchmark import main as benchmark_main
from stewart.config.compose import compose
from stewart.config.schemas import RunSpec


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
