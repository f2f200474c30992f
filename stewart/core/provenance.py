"""Where a result came from: date, machine, code version. Every report opens with it."""

from __future__ import annotations

import datetime as dt
import os
import platform
import subprocess
from dataclasses import dataclass
from importlib import metadata
from pathlib import Path

from stewart.core.paths import PROJECT_ROOT


@dataclass(frozen=True)
class GitState:
    """The commit of the working tree and whether it has uncommitted changes."""

    commit: str
    dirty: bool

    def __str__(self) -> str:
        return f"{self.commit}{' (dirty)' if self.dirty else ''}"


# what `make reports` writes into the checkout, which does not change what the code computes: the reports, and
# the rate estimators it ships into the package (stewart.deploy.shipped.ESTIMATORS)
OUTPUTS = ("reports", "stewart/deploy/estimators")


def git_state(repo: Path = PROJECT_ROOT) -> GitState:
    """Commit hash of `repo` and whether tracked files outside :data:`OUTPUTS` differ from it.

    Commit 'unknown' outside a git checkout.
    """
    try:
        commit = _git(repo, "rev-parse", "HEAD")
        outside = [f":!{folder}" for folder in OUTPUTS]
        dirty = bool(_git(repo, "status", "--porcelain", "--untracked-files=no", "--", ".", *outside))
    except (OSError, subprocess.CalledProcessError):
        return GitState("unknown", False)
    return GitState(commit, dirty)


def _git(repo: Path, *args: str) -> str:
    return subprocess.run(["git", "-C", str(repo), *args], capture_output=True, text=True, check=True).stdout.strip()


def cpu_name() -> str:
    """The CPU model as the kernel names it, else what Python's platform module says."""
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.processor() or platform.machine()


def usable_cores() -> int:
    """CPU cores this process may run on."""
    return len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else os.cpu_count() or 1


def machine_description() -> str:
    """One line: CPU, usable cores, memory and OS."""
    memory = ""
    if hasattr(os, "sysconf") and "SC_PHYS_PAGES" in os.sysconf_names:
        memory = f", {os.sysconf('SC_PHYS_PAGES') * os.sysconf('SC_PAGE_SIZE') / 2**30:.0f} GiB RAM"
    return f"{cpu_name()}, {usable_cores()} cores{memory}, {platform.system()} {platform.release()}"


def gpu_description() -> str:
    """The CUDA devices torch sees, or 'none'."""
    try:
        import torch  # optional here: kinematics uses this module without needing torch
    except ImportError:
        return "none (torch not installed)"
    if not torch.cuda.is_available():
        return "none"
    return ", ".join(torch.cuda.get_device_name(k) for k in range(torch.cuda.device_count()))


def versions(*packages: str) -> str:
    """'python 3.11.7, numpy 2.4.6, …' for the named installed packages."""
    found = [f"python {platform.python_version()}"]
    for name in packages:
        try:
            found.append(f"{name} {metadata.version(name)}")
        except metadata.PackageNotFoundError:
            found.append(f"{name} (not installed)")
    return ", ".join(found)


def report_header(title: str, packages: tuple[str, ...] = (), **extra: str) -> str:
    """A Markdown title plus the provenance lines every committed report carries."""
    lines = [
        f"# {title}",
        "",
        f"- date: {dt.datetime.now(dt.UTC).strftime('%Y-%m-%d %H:%M UTC')}",
        f"- machine: {machine_description()}",
        f"- GPU: {gpu_description()}",
        f"- git commit: {git_state()}",
        f"- software: {versions(*packages)}",
    ]
    lines += [f"- {key.replace('_', ' ')}: {value}" for key, value in extra.items()]
    return "\n".join(lines) + "\n"
