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


def test_a_checkout_is_dirty_where_code_changed_not_where_make_reports_wrote(tmp_path):
    def git(*argv: str) -> None:
        subprocess.run(["git", *argv], cwd=tmp_path, check=True, capture_output=True)

    git("init", "-q")
    for path in ("stewart/x.py", "reports/r.md", "stewart/deploy/estimators/e.npz"):
        (tmp_path / path).parent.mkdir(parents=True, exist_ok=True)
        (tmp_path / path).write_text("0")
    git("add", ".")
    git("-c", "user.name=t", "-c", "user.email=t@t", "commit", "-qm", "one")
    for output in ("reports/r.md", "stewart/deploy/estimators/e.npz"):  # a report and a shipped estimator rebuilt
        (tmp_path / output).write_text("1")
    assert not git_state(tmp_path).dirty
    (tmp_path / "stewart/x.py").write_text("1")
    assert git_state(tmp_path).dirty
