"""The strongest classical bar a learned rate estimator is measured against (docs/evaluation.md, "The bar"):
NR's poses through the best of four causal classical differentiators, each tuned over a fixed grid on
validation trajectories, for each rate group and each scoring on its own.

- causal Savitzky-Golay over SG_ORDERS × SG_WINDOWS;
- the delay-free algebraic differentiator: SG's fit over ALGEBRAIC_ORDERS × SG_WINDOWS, weighted by a Jacobi
  taper over ALGEBRAIC_TAPERS, its old end counting less (:func:`stewart.core.sensors.savgol_weights`);
- a Kalman filter over an integrator chain of KALMAN_ORDERS states (constant acceleration, jerk, snap), its
  bandwidth set by KALMAN_MEMORIES;
- adaptive windowing of AW_ORDERS over AW_WINDOWS, its tolerance AW_TOLERANCES times NR's pose noise.

The grids are fixed, not tied to any estimator's bank, so a change to the bank cannot weaken the bar. The bar
of a (scoring, group) is the part whose best member has the least validation error there; each part's best
is kept beside it, so a report can say which filter the margin is against.
"""

from __future__ import annotations

import math
from collections.abc import Iterator, Mapping, Sequence
from dataclasses import dataclass

import numpy as np

from stewart.core.channels import Motion
from stewart.core.classical import adaptive_rates, kalman_rates, kalman_settling, window_fits
from stewart.core.kinematics import PlatformSpec
from stewart.core.sensors import causal_savgol
from stewart.solvers.newton import NewtonFK

SG_ORDERS = (2, 3, 4, 5, 6)
SG_WINDOWS = (5, 7, 9, 11, 15, 21, 25, 31, 41, 51, 61, 81, 101, 121, 151, 201, 251, 301, 401, 501)  # samples
KALMAN_ORDERS = (3, 4, 5)
KALMAN_MEMORIES = tuple(round(2 ** (k / 2), 3) for k in range(-2, 17))  # samples: 0.5 … 256, a factor √2 apart
AW_ORDERS = (1, 2, 3)
AW_WINDOWS = (5, 7, 10, 14, 20, 28, 40, 56, 80, 112, 160, 224, 320, 448, 501)  # samples
AW_TOLERANCES = (1.0, 1.5, 2.0, 3.0, 4.0, 6.0, 8.0, 12.0)  # × NR's RMS pose error on the validation poses
# The Jacobi weight's exponent β at the window's old end, over SG's windows, orders to 7. Its new end's α is 0:
# over α, β in 0–8 on every suite family at 1 µm, validation chose α = 0 throughout (β 1–3 on smooth motion, 6–8
# on quick moves), and at 100 µm on sine and multisine too, where order 7 gained up to 12 % over order 6 and order
# 8 nothing more.
ALGEBRAIC_ORDERS = (2, 3, 4, 5, 6, 7)
ALGEBRAIC_TAPERS = (1.0, 2.0, 3.0, 4.0, 6.0, 8.0)
PARTS = ("savgol", "kalman", "adaptive", "algebraic")
AFTER_WARMUP = "after_warmup"  # the scoring of a bar that stands beside a filter scored after the rates' warm-up

GROUPS = {  # rate group -> its 3 channels among the 12 (pose rates, then accelerations)
    "velocity": slice(0, 3),
    "acceleration": slice(6, 9),
    "attitude_rate": slice(3, 6),
    "attitude_acceleration": slice(9, 12),
}


@dataclass(frozen=True)
class Candidate:
    """One member of a part's grid: its order and its setting (SG and the algebraic differentiator: window,
    samples; Kalman: memory, samples; adaptive windowing: tolerance, × the pose noise), and the algebraic
    differentiator's taper β (0 for the others)."""

    part: str
    order: int
    setting: float
    taper: float = 0.0

    @property
    def span(self) -> int:
        """The samples before its estimate takes its steady form: SG's and the algebraic differentiator's window,
        adaptive windowing's longest, a Kalman filter's gains' settling (:func:`kalman_settling`)."""
        if self.part == "kalman":
            return kalman_settling(self.order, self.setting)
        return AW_WINDOWS[-1] if self.part == "adaptive" else int(self.setting)

    @property
    def label(self) -> str:
        """What a report prints: the part, its order and its setting."""
        if self.part == "savgol":
            return f"SG {self.order}/{int(self.setting)}"
        if self.part == "kalman":
            return f"Kalman {self.order}, memory {self.setting:g}"
        if self.part == "algebraic":
            return f"algebraic {self.order}/{int(self.setting)}, β {self.taper:g}"
        return f"adaptive {self.order}, ±{self.setting:g}σ"


@dataclass(frozen=True)
class Choice:
    """A part's best candidate for one (scoring, group), and its RMSE on the validation trajectories."""

    candidate: Candidate
    validation_rmse: float


Scored = dict[tuple[str, str], float]  # (scoring, group) -> RMSE


def group_rmse(estimate: np.ndarray, exact: np.ndarray, starts: Mapping[str, int]) -> Scored:
    """Each group's RMSE pooled over its channels of estimates (N, T, 12) from each scoring's first step."""
    out = {}
    for scoring, first in starts.items():
        error = (estimate - exact)[:, first:]
        out |= {(scoring, g): float(np.sqrt(np.mean(error[..., rows] ** 2))) for g, rows in GROUPS.items()}
    return out


@dataclass(frozen=True, eq=False)
class Bar:
    """The bar tuned for one family and sensor: each part's best candidate per (scoring, group), and the pose
    noise (6,) (m, rad) adaptive windowing's tolerances are multiples of."""

    dt: float
    noise: np.ndarray
    choices: dict[tuple[str, str], dict[str, Choice]]

    def best(self, scoring: str, group: str) -> str:
        """The part whose best candidate has the least validation error for (`scoring`, `group`): the bar's."""
        parts = self.choices[scoring, group]
        return min(parts, key=lambda part: parts[part].validation_rmse)

    def rates(self, candidate: Candidate, poses: np.ndarray) -> np.ndarray:
        """`candidate`'s rates and accelerations (N, T, 12) of pose sequences (N, T, 6)."""
        return np.concatenate(part_rates(candidate, poses, self.dt, self.noise), axis=-1)

    def scores(self, poses: np.ndarray, exact: np.ndarray, starts: Mapping[str, int]) -> dict[str, Scored]:
        """Each part's RMSE (its own best candidate per cell) on pose sequences (N, T, 6) against exact rates and
        accelerations (N, T, 12), and the bar's (key ``bar``): part -> (scoring, group) -> RMSE. Each distinct
        candidate runs once."""
        cells = list(self.choices)
        needed = {c.candidate for parts in self.choices.values() for c in parts.values()}
        rmse = {candidate: group_rmse(self.rates(candidate, poses), exact, starts) for candidate in needed}
        out = {part: {cell: rmse[self.choices[cell][part].candidate][cell] for cell in cells} for part in PARTS}
        out["bar"] = {cell: out[self.best(*cell)][cell] for cell in cells}
        return out


@dataclass(frozen=True, eq=False)
class BarFilter:
    """One scoring's bar as a causal filter over NR's poses: each rate group's channels from the part validation
    chose for it, what a baseline that knows the family, the sensor and the quantity would run."""

    platform: PlatformSpec
    bar: Bar
    scoring: str

    @property
    def dt(self) -> float:
        """The sample interval (s) the bar was tuned at."""
        return self.bar.dt

    @property
    def chosen(self) -> dict[str, Candidate]:
        """Each rate group's candidate: the one of the part validation chose for it."""
        cells = {group: self.bar.choices[self.scoring, group] for group in GROUPS}
        return {group: parts[self.bar.best(self.scoring, group)].candidate for group, parts in cells.items()}

    @property
    def window(self) -> int:
        """The samples before every group's estimate takes its steady form (:attr:`Candidate.span`): the rows
        before are flagged warming up."""
        return max(candidate.span for candidate in self.chosen.values())

    def apply(self, poses: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Rate and acceleration (N, T, 6) of pose sequences (N, T, 6), each group by its bar; each distinct
        candidate runs once."""
        out = np.empty((*poses.shape[:-1], 12))
        found: dict[Candidate, np.ndarray] = {}
        for group, candidate in self.chosen.items():
            if candidate not in found:
                found[candidate] = self.bar.rates(candidate, poses)
            out[..., GROUPS[group]] = found[candidate][..., GROUPS[group]]
        return out[..., :6], out[..., 6:]

    def track(self, lengths: np.ndarray, initial_pose: np.ndarray) -> Motion:
        """Length sequences (N, T, 6), NR's first step from `initial_pose` (N, 6) -> pose, rate, acceleration
        (N, T, 6) each, causally."""
        pose = NewtonFK(self.platform, initial_pose=initial_pose).poses(lengths)
        return (pose, *self.apply(pose))

    @property
    def savgol(self) -> tuple[int, int]:
        """(window, order) of the SG the bar's acceleration chose: a warm-up fallback for filters that need one."""
        candidate = self.bar.choices[self.scoring, "acceleration"]["savgol"].candidate
        return int(candidate.setting), candidate.order


def bar_words() -> str:
    """The bar's parts and grids in words, for a report, from the grids themselves."""
    return (
        f"causal SG (orders {SG_ORDERS[0]}–{SG_ORDERS[-1]}, windows {SG_WINDOWS[0]}–{SG_WINDOWS[-1]} samples), the"
        f" delay-free algebraic differentiator (SG's windows, orders {ALGEBRAIC_ORDERS[0]}–{ALGEBRAIC_ORDERS[-1]},"
        f" its fit under a Jacobi taper, β {ALGEBRAIC_TAPERS[0]:g}–{ALGEBRAIC_TAPERS[-1]:g}), a Kalman filter of"
        f" order {KALMAN_ORDERS[0]}–{KALMAN_ORDERS[-1]} (memories"
        f" {KALMAN_MEMORIES[0]:g}–{KALMAN_MEMORIES[-1]:g} samples) and adaptive windowing (orders"
        f" {AW_ORDERS[0]}–{AW_ORDERS[-1]}, windows to {AW_WINDOWS[-1]})"
    )


def part_rates(candidate: Candidate, poses: np.ndarray, dt: float, noise: np.ndarray) -> tuple[np.ndarray, ...]:
    """Rate and acceleration (N, T, 6) each of pose sequences (N, T, 6) by one candidate."""
    if candidate.part in ("savgol", "algebraic"):
        return causal_savgol(poses, dt, int(candidate.setting), candidate.order, candidate.taper)
    if candidate.part == "kalman":
        return kalman_rates(poses, dt, candidate.order, candidate.setting)
    fits = window_fits(poses, dt, candidate.order, AW_WINDOWS)
    return adaptive_rates(fits, candidate.setting * noise)


def grid() -> Iterator[Candidate]:
    """Every candidate of every part, SG's and the algebraic differentiator's with a window longer than its order."""
    yield from (Candidate("savgol", o, w) for o in SG_ORDERS for w in SG_WINDOWS if w > o + 1)
    windows = [(o, w) for o in ALGEBRAIC_ORDERS for w in SG_WINDOWS if w > o + 1]
    yield from (Candidate("algebraic", o, w, b) for o, w in windows for b in ALGEBRAIC_TAPERS)
    yield from (Candidate("kalman", o, m) for o in KALMAN_ORDERS for m in KALMAN_MEMORIES)
    yield from (Candidate("adaptive", o, d) for o in AW_ORDERS for d in AW_TOLERANCES)


def _grid_scores(poses: np.ndarray, exact: np.ndarray, dt: float, noise: np.ndarray, starts: Mapping[str, int]):
    """(candidate, its validation RMSE per (scoring, group)) of every candidate of :func:`grid`; adaptive
    windowing fits its windows once an order, whatever the tolerance."""
    fits = {}
    for candidate in grid():
        if candidate.part == "adaptive":
            if candidate.order not in fits:
                fits[candidate.order] = window_fits(poses, dt, candidate.order, AW_WINDOWS)
            estimate = np.concatenate(adaptive_rates(fits[candidate.order], candidate.setting * noise), axis=-1)
        else:
            estimate = np.concatenate(part_rates(candidate, poses, dt, noise), axis=-1)
        yield candidate, group_rmse(estimate, exact, starts)


def tune_bar(dt: float, poses: np.ndarray, true_poses: np.ndarray, exact: np.ndarray, starts: Mapping[str, int]) -> Bar:
    """The bar tuned on validation: NR's poses (N, T, 6) of trajectories whose true poses (N, T, 6) and exact
    rates and accelerations (N, T, 12) are known, sampled every `dt` s; each part's candidate with the least
    RMSE per group from each scoring's first step (`starts`: scoring -> step)."""
    noise = pose_noise([(poses, true_poses)])
    best: dict[tuple[str, str], dict[str, Choice]] = {}
    for candidate, scored in _grid_scores(poses, exact, dt, noise, starts):
        for cell, rmse in scored.items():
            parts = best.setdefault(cell, {})
            if candidate.part not in parts or rmse < parts[candidate.part].validation_rmse:
                parts[candidate.part] = Choice(candidate, rmse)
    return Bar(dt, noise, best)


def pose_noise(sets: Sequence[tuple[np.ndarray, np.ndarray]]) -> np.ndarray:
    """NR's RMS pose error (6,) (m, rad) over sets of NR's poses and the true ones (N, T, 6) each, every set
    weighing alike: what adaptive windowing's tolerances are multiples of."""
    return np.sqrt(np.mean([np.mean((p - t) ** 2, axis=(0, 1)) for p, t in sets], axis=0)) + 1e-15


def tune_general_bar(dt: float, sets: Sequence[tuple[np.ndarray, np.ndarray, np.ndarray]], first: int) -> Bar:
    """The bar that must serve every motion with one filter a rate group (``stewart-fk``'s where no estimator
    applies): over validation sets of several families, each NR's poses (N, T, 6), true poses (N, T, 6) and exact
    rates and accelerations (N, T, 12) sampled every `dt` s, per group the candidate of least geometric-mean
    RMSE over the sets (every family weighs alike, whatever its scale) from step `first` (the scoring
    AFTER_WARMUP); that RMSE is its Choice's. Adaptive windowing's noise is pooled over the sets."""
    noise = pose_noise([(p, t) for p, t, _ in sets])
    mean_log: dict[Candidate, dict[tuple[str, str], float]] = {}
    for poses, _, exact in sets:
        for candidate, scored in _grid_scores(poses, exact, dt, noise, {AFTER_WARMUP: first}):
            sums = mean_log.setdefault(candidate, dict.fromkeys(scored, 0.0))
            for cell, rmse in scored.items():
                sums[cell] += math.log(rmse) / len(sets)
    choices = {}
    for cell in next(iter(mean_log.values())):
        candidate = min(mean_log, key=lambda c: mean_log[c][cell])
        choices[cell] = {candidate.part: Choice(candidate, math.exp(mean_log[candidate][cell]))}
    return Bar(dt, noise, choices)


def tuned_bar_filter(platform: PlatformSpec, dt: float, poses: np.ndarray, truth: np.ndarray, first: int) -> BarFilter:
    """The bar tuned from step `first` on validation NR poses (N, T, 6) with their exact targets (N, T, 18), as
    a filter (the scoring ``after_warmup``)."""
    bar = tune_bar(dt, poses, truth[..., :6], truth[..., 6:], {AFTER_WARMUP: first})
    return BarFilter(platform, bar, AFTER_WARMUP)
