"""Saving a figure: one home for the backend, the resolution and the file's metadata.

Figures go to files only (the Agg backend, no display), and a PNG carries no matplotlib version in its
metadata, so the same runs give the same bytes whatever matplotlib wrote them. Written atomically, and the
figure is closed, so a long report never holds its figures in memory.
"""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")

import matplotlib.pyplot as plt
from matplotlib.figure import Figure

from stewart.core.atomic import atomic_path

DPI = 110


def save_figure(fig: Figure, path: Path, dpi: int = DPI) -> Path:
    """Write `fig` to `path` (its format from the extension) atomically, close it; returns `path`."""
    try:
        with atomic_path(path) as partial:
            fig.savefig(partial, format=path.suffix.lstrip("."), dpi=dpi, metadata={"Software": None})
    finally:
        plt.close(fig)
    return path
