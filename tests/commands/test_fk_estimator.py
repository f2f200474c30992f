"""`stewart-fk` with no model: NR's pose and the rate estimator the package ships for the encoder's resolution,
better than the strongest classical bar tuned on the very log; the classical filters for the nearest step of the
package's table where no shipped estimator serves the step, SG where neither applies, with one line on stderr; a
skipped row restarts the estimator; a damaged shipped file is named."""

from dataclasses import replace

import matplotlib.pyplot as plt
import numpy as np
import pandas as pd
import pytest

from stewart.commands import fk as fk_command
from stewart.config.compose import compose
from stewart.config.schemas import RunSpec
from stewart.core import channels
from stewart.core.sensors import causal_savgol
from stewart.data.suite import family_set, measured
from stewart.deploy import shipped
from stewart.deploy.classical import classical_filter
from stewart.deploy.shipped import shipped_estimator, shipped_resolutions
from stewart.solvers.bar import tune_bar
from stewart.solvers.rate_scores import encoder_suite, steady_start, suite_spec
from tests.commands.test_fk_filter import encoder_sines
from tests.conftest import run_command

ACCELS = list(channels.TARGET_NAMES[channels.ACCELERATION])
POSES = list(channels.TARGET_NAMES[channels.POSE])


def encoder_log(tmp_path, resolution_um=10.0, dt=0.02, steps=1000, seed=3):
    """A log of one sine trajectory through an encoder of `resolution_um`, and its exact targets (T, 18)."""
    overrides = ["sensor=encoder", f"sensor.resolution_um={resolution_um}", f"data.n_steps={steps}", f"data.dt={dt}"]
    spec = RunSpec.from_config(compose(overrides))
    lengths, truth = encoder_sines(spec, np.arange(40, 41), seed=seed)
    log = pd.DataFrame(lengths[0], columns=list(channels.INPUT_NAMES[channels.POSE]))
    log.insert(0, "t", np.arange(len(log)) * dt)
    log.to_csv(tmp_path / "legs.csv", index=False)
    return tmp_path / "legs.csv", truth[0]


def solve(monkeypatch, log_path, *overrides) -> pd.DataFrame:
    out = log_path.parent / "poses.csv"
    run_command(fk_command.main, monkeypatch, f"input={log_path}", f"out={out}", *overrides)
    return pd.read_csv(out)


def rmse(estimate: np.ndarray, exact: np.ndarray) -> float:
    return float(np.sqrt(np.mean((estimate - exact) ** 2)))


def test_the_package_ships_an_estimator_for_each_resolution_of_the_suite_at_its_time_step():
    assert shipped_resolutions() == [1.0, 10.0, 100.0]
    for resolution in shipped_resolutions():
        estimator, reason = shipped_estimator(resolution, 0.02)
        assert estimator is not None, reason
        assert estimator.meta["resolution_um"] == resolution


def test_each_shipped_estimator_reads_as_what_it_is_a_memory_gate_over_the_fixed_memory_and_its_ages():
    for resolution in shipped_resolutions():
        estimator = shipped_estimator(resolution, 0.02)[0]
        assert (estimator.gate_kind, estimator.memory_kind, estimator.ages) == ("memory", "fixed", True)
        assert estimator.taus == {"accel": (1.0, 5.0, 20.0), "residual": (2.0, 8.0)}


def test_with_no_model_a_10um_logs_rates_beat_the_strongest_bar_tuned_on_that_very_log(tmp_path, monkeypatch, capsys):
    log_path, truth = encoder_log(tmp_path)
    out = solve(monkeypatch, log_path)
    assert "solver=newton + rate estimator (10 µm)" in capsys.readouterr().out
    steady = steady_start(0.02)
    ours = rmse(out[ACCELS].to_numpy()[steady:], truth[steady:, channels.ACCELERATION])
    nr_pose = out[POSES].to_numpy()[None]
    # every filter of the bar's grid, tuned on the log itself against its exact accelerations: no bar is stronger
    bar = tune_bar(0.02, nr_pose, truth[None, :, channels.POSE], truth[None, :, 6:], {"steady": steady})
    strongest = min(choice.validation_rmse for choice in bar.choices["steady", "acceleration"].values())
    assert ours < strongest
    steady = shipped_estimator(10.0, 0.02)[0].window - 1
    assert out["warming_up"].to_numpy()[: steady - 1].all()
    assert not out["warming_up"].to_numpy()[steady:].any()


def quick_move_log(tmp_path, resolution_um=10.0):
    """A log of the design suite's first quick point-to-point trajectory through an encoder of `resolution_um`,
    and its exact targets (T, 18): motion no shipped estimator trained on."""
    platform = RunSpec.from_config(compose(["sensor=encoder"])).platform
    suite, sensor = encoder_suite(suite_spec("design", 1), resolution_um)
    inputs, truth = family_set(platform, suite, "point_to_point_quick")
    lengths = measured(suite, "point_to_point_quick", sensor, inputs)[0, :, channels.POSE]
    log = pd.DataFrame(lengths, columns=list(channels.INPUT_NAMES[channels.POSE]))
    log.insert(0, "t", np.arange(len(log)) * suite.dt)
    log.to_csv(tmp_path / "legs.csv", index=False)
    return tmp_path / "legs.csv", truth[0]


def test_on_quick_moves_it_never_trained_on_the_guard_holds_the_estimate_nearer_the_truth_and_flags_those_rows(
    tmp_path, monkeypatch, capsys
):
    log_path, truth = quick_move_log(tmp_path)
    out = solve(monkeypatch, log_path)
    held = out["guarded"].to_numpy()
    assert f"{held.sum()} guarded" in capsys.readouterr().out
    assert 0 < held.mean() < 0.5
    estimator = shipped_estimator(10.0, 0.02)[0]
    assert estimator.guard is not None
    rate, accel = replace(estimator, guard=None).apply(out[POSES].to_numpy())
    first = 25  # 0.5 s: the rates' warm-up
    for bare, name in ((rate, channels.RATE), (accel, channels.ACCELERATION)):
        exact = truth[first:, name][:, :3]
        ours = out[list(channels.TARGET_NAMES[name])].to_numpy()[first:, :3]
        assert rmse(ours, exact) < rmse(bare[first:, :3], exact)


def test_where_no_shipped_estimator_serves_the_step_the_classical_filters_for_it_do(tmp_path, monkeypatch, capsys):
    log_path, _ = encoder_log(tmp_path, resolution_um=5.0, steps=700)
    out = solve(monkeypatch, log_path)
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1
    assert err[0].startswith(
        "stewart-fk: no shipped rate estimator for a 5 µm encoder (shipped: 1, 10, 100 µm; train one with stewart-train"
        " experiment=rate_gate sensor.resolution_um=5, then run=<its run>): pose rates from the classical filters"
        " tuned for a 5 µm step on the generalization suite's families (velocity "
    )
    fallback = classical_filter(5.0, 0.02, RunSpec.from_config(compose([])).platform)[0]
    expected = fallback.apply(out[POSES].to_numpy()[None])[1][0]
    np.testing.assert_allclose(out[ACCELS].to_numpy(), expected, rtol=1e-9, atol=1e-12)
    assert out["warming_up"].sum() == fallback.window - 1


def test_where_neither_applies_savgol_gives_the_rates_and_one_line_says_why(tmp_path, monkeypatch, capsys):
    log_path, _ = encoder_log(tmp_path, steps=300, dt=0.01)
    out = solve(monkeypatch, log_path)
    err = capsys.readouterr().err.strip().splitlines()
    assert err == ["stewart-fk: the log's time step is 0.01 s, but the shipped rate estimator's is 0.02 s, and the"
                   " classical fallback is tuned at 0.02 s, not 0.01 s: pose rates from causal Savitzky-Golay over"
                   " NR's poses (pose_window=51, pose_order=3)"]  # fmt: skip
    expected = causal_savgol(out[POSES].to_numpy(), 0.01, 51, 3)[1]
    np.testing.assert_allclose(out[ACCELS].to_numpy(), expected, rtol=1e-9, atol=1e-12)


def test_a_log_re_zeroed_mid_way_is_named_on_stderr_and_read_by_its_noise_never_a_traceback(
    tmp_path, monkeypatch, capsys
):
    log_path, _ = encoder_log(tmp_path, steps=400)
    log = pd.read_csv(log_path)
    log.loc[250:, "L4"] += 3.7e-6  # axis 4 re-zeroed at row 250
    log.to_csv(log_path, index=False)
    out = solve(monkeypatch, log_path)
    captured = capsys.readouterr()
    assert "the log shows no encoder step; its noise" in captured.out
    warned = [line for line in captured.err.splitlines() if "whole steps of 10 µm, but not at rows 250 " in line]
    assert len(warned) == 1
    assert len(out) == 400


def test_a_skipped_row_starts_the_estimators_window_and_memory_again(tmp_path, monkeypatch):
    log_path, _ = encoder_log(tmp_path, steps=700)
    log = pd.read_csv(log_path)
    log.loc[100, "L3"] = np.nan
    log.to_csv(log_path, index=False)
    out = solve(monkeypatch, log_path, "nan=skip")
    estimator = shipped_estimator(10.0, 0.02)[0]
    after = out.iloc[101:]
    alone = estimator.apply(after[POSES].to_numpy()[None])[1][0]  # the estimator from a fresh state there
    np.testing.assert_allclose(after[ACCELS].to_numpy(), alone, rtol=1e-9, atol=1e-12)
    warming = out["warming_up"].to_numpy()
    assert warming[:100].all()
    assert warming[101 : 101 + estimator.window - 1].all()
    assert not warming[101 + estimator.window - 1 :].any()


def test_a_damaged_shipped_estimator_exits_2_naming_the_file(tmp_path, monkeypatch, capsys):
    folder = tmp_path / "estimators"
    folder.mkdir()
    (folder / "rate_gate_10um.npz").write_bytes(b"not a zip")
    monkeypatch.setattr(shipped, "ESTIMATORS", folder)
    log_path, _ = encoder_log(tmp_path, steps=300)
    with pytest.raises(SystemExit) as stop:
        solve(monkeypatch, log_path)
    assert stop.value.code == 2
    assert "rate_gate_10um.npz" in capsys.readouterr().err
    assert not (tmp_path / "poses.csv").exists()


def test_the_shipped_estimators_reproduce_the_check_scores_their_metadata_records():
    from stewart.core.kinematics import PlatformSpec
    from stewart.solvers.rate_scores import check_scores

    assert shipped_resolutions()
    for resolution in shipped_resolutions():
        estimator = shipped_estimator(resolution, 0.02)[0]
        platform = PlatformSpec.from_config(estimator.meta["platform"])
        recorded = estimator.meta["check"]
        assert check_scores(platform, estimator, resolution) == pytest.approx(recorded, rel=1e-6)
        assert estimator.meta["git_commit"]
        assert estimator.meta["run_id"]


@pytest.mark.parametrize("resolution", [1.0, 100.0])
def test_with_no_resolution_given_the_log_says_its_own_and_its_estimator_serves_it(
    tmp_path, monkeypatch, capsys, resolution
):
    log_path, _ = encoder_log(tmp_path, resolution_um=resolution, steps=300)
    solve(monkeypatch, log_path)
    said = capsys.readouterr().out
    assert f"stewart-fk: the log's encoder step is {resolution:g} µm\n" in said
    assert f"solver=newton + rate estimator ({resolution:g} µm)" in said


def test_a_stated_resolution_the_logs_steps_contradict_exits_2_naming_both(tmp_path, monkeypatch, capsys):
    log_path, _ = encoder_log(tmp_path, resolution_um=1.0, steps=300)
    with pytest.raises(SystemExit) as stop:
        solve(monkeypatch, log_path, "resolution_um=10")
    assert stop.value.code == 2
    assert capsys.readouterr().err.strip() == (
        "stewart-fk: resolution_um=10, but the log's encoder step is 1 µm: drop resolution_um= to use the log's,"
        " or check the log"
    )
    assert not (log_path.parent / "poses.csv").exists()


def test_a_log_whose_clock_strays_from_the_estimators_step_by_less_than_the_one_tolerance_is_served(
    tmp_path, monkeypatch, capsys
):
    log_path, _ = encoder_log(tmp_path, steps=300)
    log = pd.read_csv(log_path)
    log["t"] = np.arange(len(log)) * 0.0200004  # a logger's clock, 20 ppm off
    log.to_csv(log_path, index=False)
    solve(monkeypatch, log_path)
    assert "solver=newton + rate estimator (10 µm)" in capsys.readouterr().out


def test_a_plot_draws_the_logs_rates_beside_savgols_titled_with_the_step_it_read(tmp_path, monkeypatch, capsys):
    log_path, _ = encoder_log(tmp_path, steps=700)
    solve(monkeypatch, log_path, f"plot={tmp_path / 'rates.png'}")
    assert f"stewart-fk: plot {tmp_path / 'rates.png'}" in capsys.readouterr().out
    image = plt.imread(tmp_path / "rates.png")
    assert image.shape[:2] > (400, 800)
    assert not (image[..., :3] == image[0, 0, :3]).all()  # something is drawn
