"""Causal filters over the last W poses: the window relative to its newest pose -> the rate and acceleration at
the newest sample, per degree of freedom (docs/evaluation.md, "Where learning pays").

A causal Savitzky-Golay filter is one such map, fixed by its polynomial; a least-squares FIR is the linear map
fitted to one kind of motion, and contains SG as a special case. Both see the window as offsets from its newest
sample, so a constant pose has no rate whatever its value.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from stewart.core.npz import read_npz, write_npz
from stewart.core.sensors import causal_savgol

FORMAT_VERSION = 2


def windows(poses: np.ndarray, window: int) -> np.ndarray:
    """Every full window of `poses` (N, T, 6), oldest sample first, as offsets from its newest:
    (N, T - window + 1, 6, window); window k ends at step k + window - 1."""
    if window > poses.shape[-2]:
        raise ValueError(f"model.window ({window}) is longer than the data ({poses.shape[-2]} steps)")
    view = np.lib.stride_tricks.sliding_window_view(poses, window, axis=-2)
    return view - view[..., -1:]


@dataclass(frozen=True, eq=False)
class FIRFilter:
    """A linear causal filter per DOF: rate = window · rate_weights[d], acceleration = window · accel_weights[d],
    each (6, W), over offsets from the newest of the last W poses sampled every `dt` s. Until W poses exist, a
    causal Savitzky-Golay filter of degree `fallback_order` over the last `fallback_window` stands in."""

    dt: float
    rate_weights: np.ndarray  # (6, W), 1/s
    accel_weights: np.ndarray  # (6, W), 1/s²
    fallback_window: int
    fallback_order: int

    @property
    def window(self) -> int:
        return self.rate_weights.shape[-1]

    def apply(self, poses: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Rate and acceleration (N, T, 6) of pose sequences (N, T, 6), causally: the filter from step W - 1 on,
        the Savitzky-Golay fallback before (:func:`warming_up` says where)."""
        rate, accel = self.fallback(poses)
        full = windows(poses, self.window)
        rate[..., self.window - 1 :, :] = np.einsum("...dw,dw->...d", full, self.rate_weights)
        accel[..., self.window - 1 :, :] = np.einsum("...dw,dw->...d", full, self.accel_weights)
        return rate, accel

    def fallback(self, poses: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """The Savitzky-Golay fallback's rate and acceleration (…, T, 6) of poses (…, T, 6), causally."""
        return causal_savgol(poses, self.dt, self.fallback_window, self.fallback_order)

    def step(self, window: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Rate and acceleration (6,) at the newest of one full window of poses (W, 6), oldest first."""
        offsets = (window - window[-1]).T
        return np.einsum("dw,dw->d", offsets, self.rate_weights), np.einsum("dw,dw->d", offsets, self.accel_weights)

    def save(self, path: Path, **meta: object) -> Path:
        """Write the filter, and `meta` beside it, to `path` (.npz), atomically."""
        meta = {**meta, "kind": "fir", "dt": self.dt, "window": self.window, "format_version": FORMAT_VERSION}
        meta |= {"fallback_window": self.fallback_window, "fallback_order": self.fallback_order}
        write_npz(path, {"rate_weights": self.rate_weights, "accel_weights": self.accel_weights}, meta)
        return path

    @classmethod
    def read(cls, path: Path) -> tuple[FIRFilter, dict]:
        """The filter :meth:`save` wrote, and its meta; ValueError if `path` holds something else."""
        arrays, meta = read_npz(path)
        if meta.get("kind") != "fir" or meta.get("format_version") != FORMAT_VERSION:
            raise ValueError(f"{path} is not a saved window filter of this version (it holds {sorted(arrays)})")
        weights = arrays["rate_weights"], arrays["accel_weights"]
        return cls(float(meta["dt"]), *weights, int(meta["fallback_window"]), int(meta["fallback_order"])), meta


def warming_up(steps: int, window: int) -> np.ndarray:
    """Which of `steps` steps come before the first full window: where the SG fallback estimates, (steps,)."""
    return np.arange(steps) < window - 1


def fit_fir(
    poses: np.ndarray,
    rates: np.ndarray,
    accels: np.ndarray,
    window: int,
    dt: float,
    fallback: tuple[int, int] = (21, 3),
    ridge: float = 0.0,
) -> FIRFilter:
    """The least-squares FIR of `window` samples from pose sequences (N, T, 6) to their exact rates and
    accelerations (N, T, 6) at each window's newest step, per DOF, in closed form; `fallback` (window, order)
    is the Savitzky-Golay filter that stands in before a window is full (a tuned one, best).

    The normal equations are solved for the minimum-norm solution (windows of smooth motion span few
    directions, and the newest offset is always 0); `ridge`, relative to the mean diagonal of each DOF's
    normal matrix, shrinks the weights further where the targets are noisy.
    """
    full = windows(np.asarray(poses, dtype=np.float64), window)  # (N, K, 6, W)
    end = slice(window - 1, None)
    dofs = full.shape[-2]
    rate_weights, accel_weights = np.empty((dofs, window)), np.empty((dofs, window))
    for dof in range(dofs):
        x = full[..., dof, :].reshape(-1, window)
        gram = x.T @ x
        gram[np.diag_indices(window)] += ridge * float(np.trace(gram)) / window
        targets = np.stack([rates[:, end, dof].ravel(), accels[:, end, dof].ravel()], axis=1)
        solved = np.linalg.lstsq(gram, x.T @ targets, rcond=None)[0]
        rate_weights[dof], accel_weights[dof] = solved[:, 0], solved[:, 1]
    return FIRFilter(float(dt), rate_weights, accel_weights, *fallback)
