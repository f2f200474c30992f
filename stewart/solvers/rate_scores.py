"""Scoring a rate estimator after NR on a suite's families through one encoder, against the strongest classical
bar (:mod:`stewart.solvers.bar`), with the per-family oracle beside it (docs/evaluation.md, "Where learning
pays").

Two scorings of each rate group (velocity, acceleration, attitude rate, attitude acceleration: RMSE pooled over
their three channels):

- ``steady``: from STEADY_FROM_S on, whatever the estimator's bank: the headline;
- ``from_0.5s``: from the rates' warm-up on (conf/eval/), the estimator's warm-up included.

NR runs from each trajectory's true first pose on the encoder's lengths. The bar is tuned on the family's
validation trajectories for each scoring and group on its own; the oracle is a least-squares FIR of
ORACLE_WINDOW samples fitted on the family's oracle trajectories: both know the family, as the estimator does
not. A ratio is the bar's RMSE (or one of its parts') over the estimator's: above 1 the estimator wins.
"""

from __future__ import annotations

from dataclasses import replace
from itertools import pairwise

import numpy as np
import pandas as pd

from stewart.config.compose import compose
from stewart.config.schemas import RunSpec
from stewart.core import channels
from stewart.core.kinematics import PlatformSpec
from stewart.core.rate_gate import RateGate
from stewart.core.rate_guard import Guard, guard_caps
from stewart.core.sensors import HEADLINE_RESOLUTION_UM, EncoderSpec
from stewart.core.window_filter import fit_fir
from stewart.data.suite import SuiteSpec, family_set, measured, sized
from stewart.solvers.bar import GROUPS, PARTS, group_rmse, pose_noise, tune_bar
from stewart.solvers.newton import NewtonFK

STEADY_FROM_S = 10.0  # s: where the steady scoring starts, half of a suite's 20 s trajectory
ORACLE_WINDOW = 501  # samples: the bank's longest member's, so the oracle is a ceiling over it
ORACLE_FIT_STRIDE = 2  # every 2nd window of the oracle trajectories enters its fit
SUITES = ("generalization", "design")  # conf/suite/: the project's families, and the motion designs were tried on
BEST_BY_STAGE = "best by stage"  # bank_scores' member name for the bank's best member at each warm-up stage
CHECK_TRAJECTORIES = 2  # of each generalization family: what a shipped estimator's check metrics are scored on


def suite_spec(name: str, trajectories: int | None = None) -> SuiteSpec:
    """The suite conf/suite/<name>.yaml names; with `trajectories`, that many of each family in each part
    (scored, validation, oracle)."""
    suite = SuiteSpec.from_config(compose([f"suite={name}", "run=none"], config_name="evaluate").suite)
    return suite if trajectories is None else sized(suite, trajectories)


def encoder_suite(suite: SuiteSpec, resolution_um: float) -> tuple[SuiteSpec, str]:
    """The suite and its encoder of `resolution_um`: one it has, or for any other step its first encoder at that
    step, added as ``encoder_<step>um`` (its noise a stream of its own, as every sensor's); ValueError if the
    suite has no encoder."""
    found = {k: s for k, s in suite.sensors.items() if isinstance(s, EncoderSpec)}
    for key, sensor in found.items():
        if np.isclose(sensor.resolution_um, resolution_um):
            return suite, key
    if not found:
        raise ValueError(f"suite {suite.name} has no encoder to read a {resolution_um:g} µm step with")
    key = f"encoder_{resolution_um:g}um"
    added = replace(next(iter(found.values())), resolution_um=float(resolution_um))
    return replace(suite, sensors={**suite.sensors, key: added}), key


def nr_part(
    platform: PlatformSpec, suite: SuiteSpec, family: str, sensor: str, part: str
) -> tuple[np.ndarray, np.ndarray]:
    """NR's poses (N, T, 6) of one part of a family through `sensor`, and the exact rates and accelerations
    (N, T, 12)."""
    poses, truth = nr_truth(platform, suite, family, sensor, part)
    return poses, truth[..., channels.RATE.start : channels.ACCELERATION.stop]


def nr_truth(
    platform: PlatformSpec, suite: SuiteSpec, family: str, sensor: str, part: str
) -> tuple[np.ndarray, np.ndarray]:
    """NR's poses (N, T, 6) of one part of a family through `sensor`, and the exact targets (N, T, 18)."""
    inputs, truth = family_set(platform, suite, family, part)
    lengths = measured(suite, family, sensor, inputs, part)[..., channels.POSE]
    return NewtonFK(platform, initial_pose=truth[:, 0, channels.POSE]).poses(lengths), truth


def pooled(estimate: np.ndarray, exact: np.ndarray, first: int) -> dict[str, float]:
    """Each group's RMSE pooled over its channels from step `first` on, of estimates (N, T, 12)."""
    return {group: rmse for (_, group), rmse in group_rmse(estimate, exact, {"": first}).items()}


def steady_start(dt: float) -> int:
    """The first step of the steady scoring at `dt` s a step: STEADY_FROM_S, whatever the bank (step 500 at
    50 Hz, where the oracle's window is full)."""
    return round(STEADY_FROM_S / dt)


TABLE_COLUMNS = (
    "suite",
    "family",
    "scoring",
    "group",
    "estimator rmse",
    "bar rmse",
    "bar filter",
    "oracle rmse",
    *(f"{part} {what}" for part in PARTS for what in ("rmse", "filter")),
)


def family_scores(spec: RunSpec, estimator: RateGate, suite: SuiteSpec, family: str, sensor: str) -> list[dict]:
    """One row a (scoring, group) on one family: the estimator's, the bar's, its parts' and the oracle's RMSE,
    and the filter each part chose."""
    dt = spec.data.dt
    starts = {"steady": steady_start(dt), "from_0.5s": spec.eval.first_step(channels.RATE.start, dt)}
    val_poses, val_truth = nr_truth(spec.platform, suite, family, sensor, "validation")
    bar = tune_bar(dt, val_poses, val_truth[..., channels.POSE], val_truth[..., channels.RATE.start :], starts)
    oracle_poses, oracle_exact = nr_part(spec.platform, suite, family, sensor, "oracle")
    oracle = fit_fir(
        oracle_poses,
        oracle_exact[..., :6],
        oracle_exact[..., 6:],
        ORACLE_WINDOW,
        dt,
        ladder=False,
        stride=ORACLE_FIT_STRIDE,
    )
    poses, exact = nr_part(spec.platform, suite, family, sensor, "scored")
    classical = bar.scores(poses, exact, starts)
    mine = {
        name: np.concatenate(value, axis=-1)
        for name, value in (("estimator", estimator.apply(poses)), ("oracle", oracle.apply(poses)))
    }
    rows = []
    for scoring, first in starts.items():
        scores = {name: pooled(value, exact, first) for name, value in mine.items()}
        if scoring == "from_0.5s":  # the oracle has no warm-up of its own: from 0.5 s it is not comparable
            scores["oracle"] = dict.fromkeys(GROUPS, np.nan)
        for group in GROUPS:
            choices = bar.choices[scoring, group]
            row = {"suite": suite.name, "family": family, "scoring": scoring, "group": group}
            row |= {f"{name} rmse": scores[name][group] for name in mine}
            row |= {
                "bar rmse": classical["bar"][scoring, group],
                "bar filter": choices[bar.best(scoring, group)].candidate.label,
            }
            for part in PARTS:
                row |= {
                    f"{part} rmse": classical[part][scoring, group],
                    f"{part} filter": choices[part].candidate.label,
                }
            rows.append(row)
    return rows


def warm_up_stages(estimator: RateGate, first: int, steps: int) -> list[tuple[int, int]]:
    """The stages [start, stop) of steps from `first` to `steps`, cut where a member's window fills: within one,
    the same members are ready."""
    cuts = {first, steps} | {int(r) - 1 for r in estimator.ready if first < r - 1 < steps}
    return list(pairwise(sorted(cuts)))


def bank_scores(
    platform: PlatformSpec, estimator: RateGate, suite: SuiteSpec, family: str, sensor: str, warm: int
) -> pd.DataFrame:
    """The bank's members on one family's scored trajectories, RMSE per rate group (columns scoring, member,
    group, member rmse), as :func:`family_scores` scores the estimator:

    - ``steady``: each member alone from the estimator's steady state on;
    - ``from_0.5s`` (from step `warm` on), member BEST_BY_STAGE: at each of :func:`warm_up_stages` the ready
      member with the least error there, chosen per rate group knowing the trajectories: a bound on what any gate
      over this bank can do with the warm-up's few poses."""
    poses, exact = nr_part(platform, suite, family, sensor, "scored")
    estimates = estimator.bank_estimates(poses, 1, warm)  # (N, T - warm, K, 2, 6): rates, then accelerations
    estimates = estimates.reshape(*estimates.shape[:3], 12)
    error = (estimates - exact[:, warm:, None]) ** 2  # (N, T - warm, K, 12)
    steady = steady_start(estimator.dt) - warm
    rows = []
    for k, name in enumerate(estimator.members):
        alone = pooled(estimates[:, :, k], exact[:, warm:], steady)
        rows += [
            {"scoring": "steady", "member": name, "group": group, "member rmse": rmse} for group, rmse in alone.items()
        ]
    for group, span in GROUPS.items():
        total = 0.0
        for start, stop in warm_up_stages(estimator, warm, poses.shape[1]):
            stage = error[:, start - warm : stop - warm, :, span].sum(axis=(0, 1, 3))  # (K,)
            total += stage[estimator.ready <= start + 1].min()
        rmse = float(np.sqrt(total / error[..., 0, span].size))
        rows.append({"scoring": "from_0.5s", "member": BEST_BY_STAGE, "group": group, "member rmse": rmse})
    return pd.DataFrame(rows)


def run_resolution(spec: RunSpec) -> float:
    """The encoder step (µm) a run's estimator is scored and calibrated at: its sensor's, or the headline's
    for a run with no encoder."""
    return float(spec.sensor.resolution_um) if isinstance(spec.sensor, EncoderSpec) else HEADLINE_RESOLUTION_UM


def score_suite(spec: RunSpec, estimator: RateGate, suites: tuple[str, ...] | None = None) -> tuple[dict, pd.DataFrame]:
    """Every family of each of `suites` (default SUITES) through its encoder of the run's resolution, as many
    trajectories of each as ``eval.suite_trajectories`` says: MLflow metrics
    (``suite/<suite>/<family>/<scoring>/<group>/<bar or part>_over_estimator`` and ``…/bar_over_oracle``) and the
    table of RMSEs and ratios."""
    resolution = run_resolution(spec)
    rows = []
    for name in SUITES if suites is None else suites:
        suite, sensor = encoder_suite(suite_spec(name, spec.eval.suite_trajectories), resolution)
        for family in suite.families:
            rows += family_scores(spec, estimator, suite, family, sensor)
    table = pd.DataFrame(rows, columns=TABLE_COLUMNS)
    for name in ("bar", *PARTS):
        table[f"{name} / estimator"] = table[f"{name} rmse"] / table["estimator rmse"]
    table["bar / oracle"] = table["bar rmse"] / table["oracle rmse"]
    metrics = {}
    for _, row in table.iterrows():
        key = f"suite/{row['suite']}/{row['family']}/{row['scoring']}/{row['group']}"
        metrics |= {f"{key}/{name}_over_estimator": float(row[f"{name} / estimator"]) for name in ("bar", *PARTS)}
        if np.isfinite(row["bar / oracle"]):
            metrics[f"{key}/bar_over_oracle"] = float(row["bar / oracle"])
    return metrics, table


def calibrated(
    platform: PlatformSpec, estimator: RateGate, resolution_um: float, first: int, trajectories: int | None = None
) -> RateGate:
    """`estimator` with its guard (:mod:`stewart.core.rate_guard`) calibrated from step `first` on the
    generalization suite's validation trajectories (with `trajectories`, that many of each family) through its
    encoder of `resolution_um`: motion its gate was trained on, scored by no table."""
    suite, sensor = encoder_suite(suite_spec("generalization", trajectories), resolution_um)
    bare, gaps, pairs = replace(estimator, guard=None), [], []
    for family in suite.families:
        poses, truth = nr_truth(platform, suite, family, sensor, "validation")
        pairs.append((poses, truth[..., channels.POSE]))
    noise = pose_noise(pairs)
    unbounded = Guard(estimator.dt, noise, np.full((2, 6), np.inf))
    for poses, _ in pairs:
        gaps.append((np.stack(bare.apply(poses), axis=-2) - unbounded.reference(poses))[:, first:])
    return replace(estimator, guard=Guard(estimator.dt, noise, guard_caps(np.concatenate(gaps, axis=1))))


def check_scores(platform: PlatformSpec, estimator: RateGate, resolution_um: float) -> dict[str, float]:
    """The estimator's steady-state acceleration RMSE (m/s², pooled over x, y, z) on the first
    CHECK_TRAJECTORIES of each generalization family through its encoder of `resolution_um`: cheap to recompute,
    so a shipped file's metadata can be checked against the file itself."""
    suite, sensor = encoder_suite(suite_spec("generalization"), resolution_um)
    scores = {}
    for family in suite.families:
        poses, exact = nr_part(platform, suite, family, sensor, "scored")
        rows = slice(0, CHECK_TRAJECTORIES)
        estimate = np.concatenate(estimator.apply(poses[rows]), axis=-1)
        scores[family] = pooled(estimate, exact[rows], estimator.window - 1)["acceleration"]
    return scores
