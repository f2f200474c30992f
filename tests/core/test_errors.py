"""A user's mistake: one line on stderr, exit status 2; a bug keeps its traceback; a stop: one line, 130 or 143."""

import signal

import pytest

from stewart.core.errors import CorruptFileError, Stopped, one_line, stopped, user_errors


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


@pytest.mark.parametrize(
    ("interrupt", "status", "line"),
    [
        (KeyboardInterrupt(), 130, "stewart-x: stopped by Ctrl-C; run - is KILLED"),
        (Stopped(signal.SIGTERM, "r1"), 143, "stewart-x: stopped by SIGTERM; run r1 is KILLED"),
    ],
    ids=["bare-ctrl-c", "sigterm-naming-its-run"],
)
def test_a_stop_exits_128_plus_the_signal_with_one_line_saying_how_to_go_on(interrupt, status, line, capsys):
    @user_errors("stewart-x", on_stop=lambda stop: f"run {stop.run_id or '-'} is KILLED")
    def command():
        raise interrupt

    with pytest.raises(SystemExit) as stop:
        command()
    assert stop.value.code == status
    assert capsys.readouterr().err == line + "\n"


def test_a_command_with_nothing_to_say_on_a_stop_names_the_signal_alone(capsys):
    @user_errors("stewart-x")
    def command():
        raise Stopped(signal.SIGTERM)

    with pytest.raises(SystemExit):
        command()
    assert capsys.readouterr().err == "stewart-x: stopped by SIGTERM\n"


def test_stopped_keeps_the_signal_and_adds_the_run_it_ended():
    assert isinstance(Stopped(), KeyboardInterrupt)  # whatever ends its work on Ctrl-C ends it on this
    first = stopped(Stopped(signal.SIGTERM), "r1")
    assert (first.signum, first.run_id) == (signal.SIGTERM, "r1")
    assert stopped(first).run_id == "r1"
    assert (stopped(KeyboardInterrupt()).signum, stopped(KeyboardInterrupt()).run_id) == (signal.SIGINT, None)
