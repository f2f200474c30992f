"""A user's mistake: one line on stderr, exit status 2; a bug keeps its traceback."""

import pytest

from stewart.core.errors import CorruptFileError, one_line, user_errors


def test_one_line_folds_a_message_onto_one_line_and_names_a_silent_error():
    assert one_line(ValueError("data.dt must be\n  a finite number")) == "data.dt must be a finite number"
    assert one_line(LookupError()) == "LookupError"


@pytest.mark.parametrize("error", [ValueError("bad"), FileNotFoundError("gone"), CorruptFileError("torn")])
def test_a_user_error_exits_2_with_one_line_naming_the_command(error, capsys):
    @user_errors("stewart-x")
    def command():
        raise error

    with pytest.raises(SystemExit) as stop:
        command()
    assert stop.value.code == 2
    assert capsys.readouterr().err == f"stewart-x: {one_line(error)}\n"


@pytest.mark.parametrize("error", [KeyError("key"), TypeError("bug")])
def test_a_bug_keeps_its_traceback(error):
    @user_errors("stewart-x")
    def command():
        raise error

    with pytest.raises(type(error)):
        command()


def test_hydra_full_error_shows_the_whole_trace(monkeypatch):
    monkeypatch.setenv("HYDRA_FULL_ERROR", "1")

    @user_errors("stewart-x")
    def command():
        raise ValueError("bad")

    with pytest.raises(ValueError, match="bad"):
        command()
