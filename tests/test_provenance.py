"""Provenance: every report says when, where and from which code it came."""

from stewart.provenance import git_state, report_header


def test_report_header_names_date_machine_commit_and_extras():
    header = report_header("Title", packages=("numpy",), command="`x`")
    assert header.startswith("# Title\n")
    for field in (
        "- date: ",
        "- machine: ",
        "- GPU: ",
        "- git commit: ",
        "- software: python ",
        "numpy ",
        "- command: `x`",
    ):
        assert field in header


def test_git_state_outside_a_checkout_is_unknown(tmp_path):
    state = git_state(tmp_path)
    assert state.commit == "unknown"
    assert not state.dirty
