"""`stewart-ship --guard`: each shipped estimator's guard calibrated afresh in place, its check scores those of the
file it wrote and the commit recorded; a folder that ships none, or two jobs at once, is refused naming why."""

import shutil

import pytest

from stewart.commands import ship as ship_command
from stewart.core.kinematics import PlatformSpec
from stewart.core.provenance import git_state
from stewart.core.rate_gate import RateGate
from stewart.deploy.shipped import shipped_path
from stewart.solvers.rate_scores import check_scores
from tests.conftest import run_command


@pytest.mark.slow
def test_a_shipped_estimators_guard_is_calibrated_in_place_and_its_check_scores_are_the_guarded_files(
    tmp_path, monkeypatch, capsys
):
    shutil.copy(shipped_path(100.0), tmp_path)
    run_command(ship_command.main, monkeypatch, "--guard", "--out", str(tmp_path))
    assert f"guarded {tmp_path / 'rate_gate_100um.npz'}" in capsys.readouterr().out
    guarded = RateGate.read(shipped_path(100.0, tmp_path))
    assert guarded.guard is not None
    assert (guarded.guard.caps > 0).all()
    assert guarded.meta["guard_commit"] == str(git_state())
    platform = PlatformSpec.from_config(guarded.meta["platform"])
    assert guarded.meta["check"] == pytest.approx(check_scores(platform, guarded, 100.0), rel=1e-9)


def test_a_folder_that_ships_no_estimator_is_refused_naming_it(tmp_path, monkeypatch, capsys):
    with pytest.raises(SystemExit) as stopped:
        run_command(ship_command.main, monkeypatch, "--guard", "--out", str(tmp_path))
    assert stopped.value.code == 2
    assert f"no shipped rate estimators in {tmp_path}" in capsys.readouterr().err


def test_the_fallback_table_and_the_guards_at_once_are_refused(monkeypatch, capsys):
    with pytest.raises(SystemExit) as stopped:
        run_command(ship_command.main, monkeypatch, "--guard", "--classical")
    assert stopped.value.code == 2
    assert "--classical and --guard are two jobs" in capsys.readouterr().err
