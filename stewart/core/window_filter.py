"""Causal filters over the last W poses: the window relative to its newest pose -> the rate and acceleration at
the newest sample, per degree of freedom (docs/evaluation.md, "Where learning pays").

A causal Savitzky-Golay filter is one such map, fixed by its polynomial; a least-squares FIR is the linear map
fitted to one kind of motion, and contains SG as a special case. Both see the window as offsets from its newest
sample, so a constant pose has no rate whatever its value.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import ClassVar

import numpy as np

from stewart.core.npz import read_npz, write_npz
from stewart.core.sensors import causal_savgol

FORMAT_VERSION = 4  # 3: the filter's kind is in the meta, fir or a learned one; 4: the warm-up ladder

LADDER_MIN = 9  # samples: the shortest warm-up FIR, a cubic's fit with some averaging


def ladder_lengths(window: int) -> tuple[int, ...]:
    """The warm-up FIRs' lengths under `window`: W/2, W/4, …, none under LADDER_MIN, shortest first."""
    lengths = []
    while window // 2 >= LADDER_MIN:
        window //= 2
        lengths.append(window)
    return tuple(reversed(lengths))


def check_window(window: int, steps: int) -> None:
    """ValueError naming model.window if a window of `window` samples is longer than `steps` steps of data."""
    if window > steps:
        raise ValueError(f"model.window ({window}) is longer than the data ({steps} steps)")


def windows(poses: np.ndarray, window: int) -> np.ndarray:
    """Every full window of `poses` (N, T, 6), oldest sample first, as offsets from its newest:
    (N, T - window + 1, 6, window); window k ends at step k + window - 1."""
    check_window(window, poses.shape[-2])
    view = np.lib.stride_tricks.sliding_window_view(poses, window, axis=-2)
    return view - view[..., -1:]


@dataclass(frozen=True, eq=False)
class WindowFilter:
    """A causal filter over the last `window` poses sampled every `dt` s: :meth:`estimate` maps full windows of
    offsets to rates and accelerations. Until W poses exist, the longest FIR of the warm-up `ladder` (shorter
    least-squares FIRs, shortest first) that the history fills stands in, and before the shortest, a causal
    Savitzky-Golay filter of degree `fallback_order` over the last `fallback_window`. Subclasses give `window`,
    `estimate` and `arrays`."""

    dt: float
    fallback_window: int
    fallback_order: int
    ladder: tuple[FIRFilter, ...] = field(default=(), kw_only=True)

    kind: ClassVar[str] = ""

    @property
    def window(self) -> int:
        raise NotImplementedError

    def estimate(self, offsets: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Windows of offsets from their newest pose (…, 6, W), oldest first -> rate, acceleration (…, 6)."""
        raise NotImplementedError

    def arrays(self) -> dict[str, np.ndarray]:
        """What :meth:`save` writes beside the meta, and the subclass's ``from_arrays`` reads back."""
        raise NotImplementedError

    def apply(self, poses: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Rate and acceleration (N, T, 6) of pose sequences (N, T, 6), causally: the filter from step W - 1 on,
        its warm-up before (:func:`warming_up` says where): each ladder FIR from its own length on, the
        Savitzky-Golay fallback before the shortest."""
        check_window(self.window, poses.shape[-2])
        rate, accel = self.fallback(poses)
        stages: tuple[WindowFilter, ...] = (*self.ladder, self)
        for stage, after in zip(stages, [s.window for s in stages[1:]] + [None], strict=True):
            head = poses if after is None else poses[..., : after - 1, :]  # the steps before the next stage's
            if stage.window <= head.shape[-2]:
                region = slice(stage.window - 1, head.shape[-2])
                rate[..., region, :], accel[..., region, :] = stage.estimate(windows(head, stage.window))
        return rate, accel

    def warmup_stage(self, count: int) -> FIRFilter | None:
        """The ladder FIR that estimates once `count` (< W) poses exist: the longest they fill, None before the
        shortest (the Savitzky-Golay fallback's turn)."""
        filled = [stage for stage in self.ladder if stage.window <= count]
        return filled[-1] if filled else None

    def fallback(self, poses: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """The Savitzky-Golay fallback's rate and acceleration (…, T, 6) of poses (…, T, 6), causally."""
        return causal_savgol(poses, self.dt, self.fallback_window, self.fallback_order)

    def step(self, window: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Rate and acceleration (6,) at the newest of one full window of poses (W, 6), oldest first."""
        return self.estimate((window - window[-1]).T)

    def stepper(self) -> WindowStepper:
        """A stepper that keeps the last W poses in a ring buffer."""
        return WindowStepper(self)

    def meta(self) -> dict[str, object]:
        """What identifies the filter beside its arrays: kind, sample interval, window, warm-up."""
        return {
            "kind": self.kind,
            "dt": self.dt,
            "window": self.window,
            "fallback_window": self.fallback_window,
            "fallback_order": self.fallback_order,
            "ladder": [stage.window for stage in self.ladder],
            "format_version": FORMAT_VERSION,
        }

    def save(self, path: Path, **meta: object) -> Path:
        """Write the filter, its warm-up ladder, and `meta` beside them, to `path` (.npz), atomically."""
        ladder = {f"ladder/{stage.window}/{k}": v for stage in self.ladder for k, v in stage.arrays().items()}
        write_npz(path, self.arrays() | ladder, {**meta, **self.meta()})
        return path


@dataclass(frozen=True, eq=False)
class FIRFilter(WindowFilter):
    """A linear causal filter per DOF: rate = window · rate_weights[d], acceleration = window · accel_weights[d],
    each (6, W), over offsets from the newest of the last W poses."""

    rate_weights: np.ndarray = field(kw_only=True)  # (6, W), 1/s
    accel_weights: np.ndarray = field(kw_only=True)  # (6, W), 1/s²

    kind: ClassVar[str] = "fir"

    @property
    def window(self) -> int:
        return self.rate_weights.shape[-1]

    def estimate(self, offsets: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        return np.einsum("...dw,dw->...d", offsets, self.rate_weights), np.einsum(
            "...dw,dw->...d", offsets, self.accel_weights
        )

    def arrays(self) -> dict[str, np.ndarray]:
        return {"rate_weights": self.rate_weights, "accel_weights": self.accel_weights}

    @property
    def n_parameters(self) -> int:
        """Its weights."""
        return int(self.rate_weights.size + self.accel_weights.size)

    @classmethod
    def from_file(cls, arrays: dict[str, np.ndarray], meta: dict) -> FIRFilter:
        """The filter from its file's arrays and meta (:func:`read_filter_file`)."""
        return cls(**warmup_fields(arrays, meta), **fir_weights(arrays))

    @classmethod
    def read(cls, path: Path) -> tuple[FIRFilter, dict]:
        """The filter :meth:`save` wrote, and its meta; ValueError if `path` holds something else."""
        arrays, meta = read_filter_file(path)
        if meta["kind"] != cls.kind:
            raise ValueError(f"{path} holds a {meta['kind']} filter, not a {cls.kind}")
        return cls.from_file(arrays, meta), meta


def fir_weights(arrays: dict[str, np.ndarray], prefix: str = "") -> dict[str, np.ndarray]:
    """An FIR's rate and acceleration weights among a filter file's arrays, under `prefix`."""
    return {k: arrays[f"{prefix}{k}"] for k in ("rate_weights", "accel_weights")}


def read_filter_file(path: Path) -> tuple[dict[str, np.ndarray], dict]:
    """The arrays and meta of a filter file that :meth:`WindowFilter.save` (or a stream filter) wrote;
    ValueError if `path` holds something else."""
    arrays, meta = read_npz(path)
    if "kind" not in meta or meta.get("format_version") != FORMAT_VERSION:
        raise ValueError(f"{path} is not a saved pose filter of this version (it holds {sorted(arrays)})")
    return arrays, meta


def warmup_fields(arrays: dict[str, np.ndarray], meta: dict) -> dict[str, object]:
    """A window filter's base fields (sample interval, fallback, warm-up ladder) from its file's arrays and meta."""
    base: dict[str, object] = {
        "dt": float(meta["dt"]),
        "fallback_window": int(meta["fallback_window"]),
        "fallback_order": int(meta["fallback_order"]),
    }
    ladder = tuple(FIRFilter(**base, **fir_weights(arrays, f"ladder/{n}/")) for n in meta["ladder"])
    return base | {"ladder": ladder}


@dataclass
class WindowStepper:
    """One pose at a time: the last W poses in a ring buffer, the fallback until W exist."""

    filter: WindowFilter
    count: int = 0
    buffer: np.ndarray = field(init=False)

    def __post_init__(self) -> None:
        self.buffer = np.empty((self.filter.window, 6))

    @property
    def warming_up(self) -> bool:
        """Whether the last estimate came from the warm-up (a ladder FIR or the Savitzky-Golay fallback): fewer
        than W poses so far."""
        return self.count < self.filter.window

    def push(self, pose: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """The newest pose (6,) -> rate, acceleration (6,) at it."""
        window = self.filter.window
        self.buffer[self.count % window] = pose
        self.count += 1
        if not self.warming_up:
            return self.filter.step(np.roll(self.buffer, -(self.count % window), axis=0))
        stage = self.filter.warmup_stage(self.count)
        if stage is not None:
            return stage.step(self.buffer[self.count - stage.window : self.count])
        recent = self.buffer[None, max(0, self.count - self.filter.fallback_window) : self.count]  # all it reads
        return tuple(x[0, -1] for x in self.filter.fallback(recent))


def warming_up(steps: int, window: int) -> np.ndarray:
    """Which of `steps` steps come before the first full window: where the warm-up estimates, (steps,)."""
    return np.arange(steps) < window - 1


def group_scale(targets: np.ndarray, groups: np.ndarray | None = None) -> np.ndarray:
    """Each sequence's group's spread of each target channel: the root mean square over the group's sequences
    (N, T, C) -> (N, C), a group per distinct value of `groups` (N,), one group if None. Errors divided by it
    weigh each family of a mixture alike, slow or fast, as per-family ratios do."""
    groups = np.zeros(len(targets)) if groups is None else np.asarray(groups)
    scale = np.empty((len(targets), targets.shape[-1]))
    for group in np.unique(groups):
        rows = groups == group
        scale[rows] = np.sqrt(np.mean(np.square(targets[rows]), axis=(0, 1))) + 1e-12
    return scale


def fit_fir(
    poses: np.ndarray,
    rates: np.ndarray,
    accels: np.ndarray,
    window: int,
    dt: float,
    fallback: tuple[int, int] = (21, 3),
    scale: np.ndarray | None = None,
    ladder: bool = True,
    stride: int = 1,
) -> FIRFilter:
    """The least-squares FIR of `window` samples from pose sequences (N, T, 6) to their exact rates and
    accelerations (N, T, 6) at each window's newest step, per DOF, in closed form, with its warm-up `ladder` of
    least-squares FIRs over :func:`ladder_lengths` fitted alike (if True); `fallback` (window, order) is the
    Savitzky-Golay filter that stands in before the shortest (a tuned one, best). Each sequence's errors are
    divided by its row of `scale` (N, 12), rates then accelerations (:func:`group_scale`), if given. Only every
    `stride`-th window enters the fit: neighbouring windows of smooth motion add little, and a long window's
    normal equations cost its length squared a window.

    The normal equations are solved for the minimum-norm solution: windows of smooth motion span few
    directions, and the newest offset is always 0.
    """
    full = windows(np.asarray(poses, dtype=np.float64), window)[:, ::stride]  # (N, K, 6, W)
    end = slice(window - 1, None, stride)
    dofs = full.shape[-2]
    scale = np.ones((len(full), 12)) if scale is None else scale
    targets = np.stack([rates[:, end], accels[:, end]], axis=-1)  # (N, K, 6, 2)
    solved = np.empty((2, dofs, window))
    for dof in range(dofs):
        divisor = scale[:, [dof, 6 + dof]]  # (N, 2): the rate's and the acceleration's
        # one set of normal equations for both where both divide alike (no scale): the Gram matrix is the cost
        for group in ([0, 1],) if np.array_equal(divisor[:, 0], divisor[:, 1]) else ([0], [1]):
            d = divisor[:, group[0], None, None]
            x = (full[..., dof, :] / d).reshape(-1, window)
            y = (targets[:, :, dof, group] / d).reshape(-1, len(group))
            solved[group, dof] = np.linalg.lstsq(x.T @ x, x.T @ y, rcond=None)[0].T
    weights = {"rate": solved[0], "accel": solved[1]}
    stages = tuple(
        fit_fir(poses, rates, accels, n, dt, fallback, scale, ladder=False, stride=stride)
        for n in ladder_lengths(window)
        if ladder
    )
    return FIRFilter(float(dt), *fallback, ladder=stages, rate_weights=weights["rate"], accel_weights=weights["accel"])
