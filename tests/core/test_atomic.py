"""Atomic writes: a reader sees the old file or the whole new one, never half of one, and no litter."""

import pandas as pd
import pytest

from stewart.core.atomic import atomic_path, replaced_folder, staged, write_table, write_text


def fail_inside(context, name=None):
    """Write into `context` (a path, or a folder with a file `name`), then fail before it completes."""
    with context as place:
        (place / name if name else place).write_text("half")
        raise RuntimeError("disk full")


def test_a_failed_write_leaves_the_old_file_and_no_partial_file(tmp_path):
    target = tmp_path / "out.txt"
    write_text(target, "old")
    with pytest.raises(RuntimeError):
        fail_inside(atomic_path(target))
    assert target.read_text() == "old"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["out.txt"]


def test_a_table_is_written_by_its_extension_and_another_extension_is_refused(tmp_path):
    frame = pd.DataFrame({"a": [1, 2], "b": [0.5, 1.5]})
    write_table(frame, tmp_path / "t.csv")
    write_table(frame, tmp_path / "sub" / "t.parquet")
    pd.testing.assert_frame_equal(pd.read_csv(tmp_path / "t.csv"), frame)
    pd.testing.assert_frame_equal(pd.read_parquet(tmp_path / "sub" / "t.parquet"), frame)
    with pytest.raises(ValueError, match=r"must be \.csv or \.parquet, got \.xlsx"):
        write_table(frame, tmp_path / "t.xlsx")


def test_a_staged_folder_lands_only_when_the_block_completes(tmp_path):
    out = tmp_path / "report"
    with pytest.raises(RuntimeError):
        fail_inside(staged(out), "a.md")
    assert not out.exists()
    write_text(out / "kept.csv", "kept")
    with staged(out) as staging:
        (staging / "a.md").write_text("a")
    assert {p.name: p.read_text() for p in out.iterdir()} == {"a.md": "a", "kept.csv": "kept"}


def test_a_replaced_folder_is_swapped_in_whole_or_not_at_all(tmp_path):
    out = tmp_path / "export"
    with replaced_folder(out) as new:
        (new / "first").write_text("1")
    with pytest.raises(RuntimeError):
        fail_inside(replaced_folder(out), "second")
    assert [p.name for p in out.iterdir()] == ["first"]
    with replaced_folder(out) as new:
        (new / "third").write_text("3")
    assert [p.name for p in out.iterdir()] == ["third"]
    assert sorted(p.name for p in tmp_path.iterdir()) == ["export"]
