"""`stewart-fk run=<filter>`: NR's pose and the filter's rates over an encoder log, better than Savitzky-Golay on
that log, as the exact rates of the trajectory that made it say; without a filter, NR's rates come from a causal
cubic on its poses, better than the leg rates mapped through the kinematics."""

import numpy as np
import pandas as pd
import pytest

from stewart.commands import fk as fk_command
from stewart.config.compose import compose
from stewart.config.schemas import RunSpec
from stewart.core import channels
from stewart.core.kinematics import pose_rates
from stewart.core.sensors import causal_savgol, estimate_rates
from stewart.core.trajectories import draw
from stewart.core.window_filter import fit_fir
from stewart.data.samples import samples
from stewart.solvers.learned_filter import LearnedFilterFK
from stewart.solvers.newton import FILTER_WINDOWS, NewtonFK
from tests.conftest import run_command

ENCODER = ["sensor=encoder", "data.n_steps=600"]  # 10 µm, the paper's sine process at 0.02 s
WINDOW, SKIP = 101, 150


def encoder_sines(spec: RunSpec, rows: np.ndarray, seed: int):
    """Trajectories `rows` of the run's process: encoder lengths (n, T, 6) and exact targets (n, T, 18)."""
    params = draw(spec.platform, spec.trajectory, spec.data.n_steps, spec.data.dt, spec.seed, rows).parameters
    inputs, truth = samples(spec.platform, spec.trajectory, params, spec.data.n_steps, spec.data.dt)
    rng = np.random.default_rng(seed)
    lengths = np.stack([spec.sensor.measure(channels.split(x), spec.data.dt, rng)[0] for x in inputs])
    return lengths, truth


def test_a_filter_gives_a_logs_rates_better_than_the_best_savgol_on_it(tmp_path, monkeypatch, capsys):
    spec = RunSpec.from_config(compose(ENCODER))
    lengths, truth = encoder_sines(spec, np.arange(30), seed=1)
    poses = NewtonFK(spec.platform, initial_pose=truth[:, 0, channels.POSE]).poses(lengths)
    fir = fit_fir(poses, truth[..., channels.RATE], truth[..., channels.ACCELERATION], WINDOW, spec.data.dt)
    path = LearnedFilterFK(spec.platform, fir).save(tmp_path / "filter.npz")
    log_lengths, log_truth = encoder_sines(spec, np.arange(30, 31), seed=2)
    log = pd.DataFrame(log_lengths[0], columns=list(channels.INPUT_NAMES[channels.POSE]))
    log.insert(0, "t", np.arange(len(log)) * spec.data.dt)
    log.to_csv(tmp_path / "legs.csv", index=False)
    run_command(
        fk_command.main, monkeypatch, f"input={tmp_path / 'legs.csv'}", f"out={tmp_path / 'poses.csv'}", f"run={path}"
    )
    assert "with solver=filter" in capsys.readouterr().out
    out = pd.read_csv(tmp_path / "poses.csv")
    accel_names = list(channels.TARGET_NAMES[channels.ACCELERATION])
    exact = log_truth[0, SKIP:, channels.ACCELERATION]
    filtered = np.sqrt(np.mean((out[accel_names].to_numpy()[SKIP:] - exact) ** 2))
    nr_pose = out[list(channels.TARGET_NAMES[channels.POSE])].to_numpy()
    best_savgol = min(
        np.sqrt(np.mean((causal_savgol(nr_pose, spec.data.dt, w, 3)[1][SKIP:] - exact) ** 2)) for w in FILTER_WINDOWS
    )  # tuned on the log itself: the strongest SG there is
    assert filtered < best_savgol


def test_a_filter_fitted_at_another_rate_is_refused_naming_the_log_step(tmp_path, monkeypatch, capsys):
    spec = RunSpec.from_config(compose(ENCODER))
    lengths, truth = encoder_sines(spec, np.arange(3), seed=1)
    fir = fit_fir(lengths, truth[..., channels.RATE], truth[..., channels.ACCELERATION], 9, 0.01)
    path = LearnedFilterFK(spec.platform, fir).save(tmp_path / "filter.npz")
    log = pd.DataFrame(lengths[0], columns=list(channels.INPUT_NAMES[channels.POSE]))
    log.insert(0, "t", np.arange(len(log)) * spec.data.dt)
    log.to_csv(tmp_path / "legs.csv", index=False)
    with pytest.raises(SystemExit) as stop:
        run_command(
            fk_command.main,
            monkeypatch,
            f"input={tmp_path / 'legs.csv'}",
            f"out={tmp_path / 'poses.csv'}",
            f"run={path}",
        )
    assert stop.value.code == 2
    assert "the log's time step (t)=0.02 s, but the filter was fitted at 0.01 s" in capsys.readouterr().err
    assert not (tmp_path / "poses.csv").exists()


def test_without_a_filter_nrs_rates_on_an_encoder_log_come_from_its_poses_better_than_from_the_lengths(
    tmp_path, monkeypatch
):
    spec = RunSpec.from_config(compose(ENCODER))
    lengths, truth = encoder_sines(spec, np.arange(3), seed=2)
    for k in range(3):
        log = pd.DataFrame(lengths[k], columns=list(channels.INPUT_NAMES[channels.POSE]))
        log.insert(0, "t", np.arange(len(log)) * spec.data.dt)
        log.to_csv(tmp_path / "legs.csv", index=False)
        out_path = tmp_path / "poses.csv"
        run_command(fk_command.main, monkeypatch, f"input={tmp_path / 'legs.csv'}", f"out={out_path}", "solver=newton")
        out = pd.read_csv(out_path)
        exact = truth[k, SKIP:, channels.ACCELERATION]
        ours = out[list(channels.TARGET_NAMES[channels.ACCELERATION])].to_numpy()[SKIP:]
        pose = out[list(channels.TARGET_NAMES[channels.POSE])].to_numpy()
        leg_rates = estimate_rates(lengths[k], spec.data.dt, "savgol", 15, 2)  # the earlier default, on the legs
        from_legs = pose_rates(spec.platform, pose, *leg_rates)[1][SKIP:]
        assert np.sqrt(np.mean((ours - exact) ** 2)) < 0.5 * np.sqrt(np.mean((from_legs - exact) ** 2))
