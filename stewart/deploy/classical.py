"""The classical fallback ``stewart-fk`` gives where no shipped rate estimator serves a log's encoder step: for
each step of a grid (:data:`STEPS_UM`, 0.5–200 µm), the strongest classical bar tuned to serve every
generalization family with one filter a rate group (:func:`stewart.solvers.bar.tune_general_bar`), on the suite's
validation trajectories through an encoder of that step, scored from the rates' warm-up (0.5 s) on.

``stewart-ship --classical`` (a step of ``make reports``, :func:`stewart.deploy.ship.build_classical`) builds the
table into ``stewart/deploy/estimators/classical.json`` with its provenance; :func:`classical_filter` reads it,
and serves a step by the grid's nearest in ratio. The grid's neighbours are at most 1.5× apart.
"""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np

from stewart.core.atomic import write_text
from stewart.core.errors import CorruptFileError
from stewart.core.kinematics import PlatformSpec
from stewart.core.sampling import DT_RTOL
from stewart.deploy.shipped import ESTIMATORS, STEP_RTOL
from stewart.solvers.bar import AFTER_WARMUP, GROUPS, Bar, BarFilter, Candidate, Choice

CLASSICAL = ESTIMATORS / "classical.json"
FORMAT = "stewart-classical-fallback/1"
STEPS_UM = (0.5, 0.7, 1.0, 1.5, 2.0, 3.0, 4.0, 5.0, 7.0, 10.0, 15.0, 20.0, 30.0, 40.0, 50.0, 70.0, 100.0, 150.0, 200.0)
SUITE = "generalization"


def write_classical(table: dict, path: Path = CLASSICAL) -> Path:
    """`table` into `path` (JSON), atomically."""
    write_text(path, json.dumps(table, indent=1) + "\n")
    return path


def read_classical(path: Path = CLASSICAL) -> dict:
    """The table :func:`write_classical` wrote; CorruptFileError naming `path` if it holds something else."""
    try:
        table = json.loads(path.read_text())
    except (OSError, ValueError) as error:
        raise CorruptFileError(f"{path}: not a classical fallback table ({error})") from error
    if not isinstance(table, dict) or table.get("format") != FORMAT or not table.get("steps"):
        raise CorruptFileError(f"{path} is not a classical fallback table ({FORMAT})")
    return table


def classical_filter(
    step_um: float, dt: float, platform: PlatformSpec, path: Path = CLASSICAL
) -> tuple[BarFilter | None, str]:
    """The fallback for a log sampled every `dt` s from an encoder of `step_um` µm: its grid's nearest step's
    filters and a sentence naming them; or None and a sentence saying why none applies (no table, another
    time step, a step outside the grid)."""
    if not path.exists():
        return None, f"no classical fallback table at {path}"
    table = read_classical(path)
    if not np.isclose(dt, table["dt"], rtol=DT_RTOL, atol=0.0):
        return None, f"the classical fallback is tuned at {table['dt']:g} s, not {dt:g} s"
    steps = [entry["step_um"] for entry in table["steps"]]
    if not min(steps) * (1 - STEP_RTOL) <= step_um <= max(steps) * (1 + STEP_RTOL):
        return None, f"the classical fallback covers {min(steps):g}–{max(steps):g} µm, not {step_um:g} µm"
    entry = min(table["steps"], key=lambda e: abs(math.log(e["step_um"] / step_um)))
    choices = {}
    for group in GROUPS:
        pick = dict(entry["choices"][group])
        rmse = pick.pop("rmse")
        choices[AFTER_WARMUP, group] = {pick["part"]: Choice(Candidate(**pick), rmse)}
    bar = Bar(float(table["dt"]), np.asarray(entry["noise"], dtype=np.float64), choices)
    fallback = BarFilter(platform, bar, AFTER_WARMUP)
    labels = "; ".join(f"{group} {c.label}" for group, c in fallback.chosen.items())
    return fallback, (
        f"the classical filters tuned for a {entry['step_um']:g} µm step on the {table['suite']} suite's"
        f" families ({labels})"
    )
