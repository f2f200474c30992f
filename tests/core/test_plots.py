"""Saving a figure: written whole, closed, and the same figure gives the same bytes."""

import matplotlib.pyplot as plt

from stewart.core.plots import save_figure


def draw():
    fig, ax = plt.subplots()
    ax.plot([0, 1, 2], [0, 1, 4])
    return fig


def test_a_saved_figure_is_a_closed_png_with_the_same_bytes_each_time(tmp_path):
    before = len(plt.get_fignums())
    first, second = save_figure(draw(), tmp_path / "a.png"), save_figure(draw(), tmp_path / "b.png")
    assert first.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert first.read_bytes() == second.read_bytes()  # no version or date in the metadata
    assert b"matplotlib" not in first.read_bytes()
    assert len(plt.get_fignums()) == before
    assert sorted(p.name for p in tmp_path.iterdir()) == ["a.png", "b.png"]
