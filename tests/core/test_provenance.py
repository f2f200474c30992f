"""Provenance: every report says when, where and from which code it came."""

import datetime as dt
import os
import platform
import subprocess

import numpy as np

from stewart.core.paths import PROJECT_ROOT
from stewart.core.provenance import git_state, report_header


def test_report_header_names_date_machine_commit_and_extras():
    before = dt.datetime.now(dt.UTC).replace(second=0, microsecond=0)
    header = report_header("Title", packages=("numpy",), command="`x`")
    after = dt.datetime.now(dt.UTC)
    assert header.startswith("# Title\n")
    fields = dict(line[2:].split(": ", 1) for line in header.splitlines() if line.startswith("- "))
    stamp = dt.datetime.strptime(fields["date"], "%Y-%m-%d %H:%M UTC").replace(tzinfo=dt.UTC)
    assert before <= stamp <= after
    assert f"{len(os.sched_getaffinity(0))} cores" in fields["machine"]
    commit = subprocess.run(["git", "rev-parse", "HEAD"], cwd=PROJECT_ROOT, capture_output=True, text=True).stdout
    assert fields["git commit"].split()[0] == commit.strip()
    assert fields["software"] == f"python {platform.python_version()}, numpy {np.__version__}"
    assert fields["command"] == "`x`"


def test_git_state_outside_a_checkout_is_unknown(tmp_path):
    state = git_state(tmp_path)
    assert state.commit == "unknown"
    assert not state.dirty
