"""``stewart-fk … plot=<png>``: the log's rates as a person would look at them.

Two panels over the log's time: the position rates and accelerations ``stewart-fk`` wrote, beside the classical
bar's, causal Savitzky-Golay over the same NR poses (``pose_window``, ``pose_order``: the fallback it would use);
rows flagged as warming up are shaded, and the title names the encoder step it read from the log. Imported only
when a plot is asked for, so the default path loads no matplotlib.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pandas as pd

from stewart.core import channels
from stewart.core.plots import save_figure
from stewart.core.sensors import causal_savgol

START_S = 1.0  # s: the scale is that of what follows the first second, whose start-up fits swing widely


def plot_log(out: pd.DataFrame, path: Path, title: str, dt: float, window: int, order: int) -> Path:
    """Draw `out` (``stewart-fk``'s table) into `path` (a PNG), titled `title`: its position rates and
    accelerations beside causal SG (`window` samples of degree `order`, at the log's step `dt` s) over the same
    poses, the warming-up rows and those the guard held shaded; returns `path`."""
    import matplotlib.pyplot as plt

    kept = ~out["skipped"].to_numpy()
    t = out["t"].to_numpy()[kept]
    pose = out.loc[kept, list(channels.TARGET_NAMES[channels.POSE])].to_numpy()
    bar = causal_savgol(pose, dt, window, order)
    fig, panels = plt.subplots(2, 1, figsize=(10, 6), sharex=True)
    for panel, group, unit, ours in zip(
        panels, (channels.RATE, channels.ACCELERATION), ("m/s", "m/s²"), (0, 1), strict=True
    ):
        names = list(channels.TARGET_NAMES[group])[:3]
        for axis, (name, colour) in enumerate(zip(names, ("C0", "C1", "C2"), strict=True)):
            panel.plot(t, out.loc[kept, name].to_numpy(), color=colour, lw=1.0, label=f"{name}, stewart-fk")
            panel.plot(t, bar[ours][:, axis], color=colour, lw=0.8, ls="--", alpha=0.7, label=f"{name}, SG")
        for flag, colour, label in (("warming_up", "0.85", "warming up"), ("guarded", "#f4c7c3", "guard held")):
            rows = out[flag].to_numpy()[kept]
            if rows.any():
                shade = {"transform": panel.get_xaxis_transform(), "color": colour, "label": label}
                panel.fill_between(t, 0, 1, where=rows, **shade)
        steady = t >= t[0] + START_S if (t >= t[0] + START_S).any() else np.ones(len(t), dtype=bool)
        seen = np.concatenate([out.loc[kept, names].to_numpy()[steady].ravel(), bar[ours][steady, :3].ravel()])
        low, high = np.percentile(seen, [0.5, 99.5])
        margin = 0.2 * (high - low) + 1e-12
        panel.set_ylim(low - margin, high + margin)
        panel.set_ylabel(unit)
        panel.legend(fontsize=7, ncol=4, loc="upper right")
    panels[-1].set_xlabel("t (s)")
    panels[0].set_title(title, fontsize=9)
    fig.tight_layout()
    return save_figure(fig, path)


def plot_title(log: Path, reading: str, solver: str) -> str:
    """The plot's title: the log, what its lengths say of the encoder, and what gave the rates."""
    return f"{log.name}: {reading}; rates from {solver} (solid), causal SG (dashed)"
