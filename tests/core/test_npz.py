"""The `.npz` store: an interrupted write leaves nothing behind, a damaged file is named on read."""

import numpy as np
import pytest

from stewart.core.errors import CorruptFileError
from stewart.core.npz import Chunked, read_npz, write_npz


def test_an_interrupted_write_leaves_nothing_behind(tmp_path):
    def chunks():
        yield np.zeros((2, 3))
        raise KeyboardInterrupt

    with pytest.raises(KeyboardInterrupt):
        write_npz(tmp_path / "x.npz", {"a": Chunked((4, 3), np.dtype(float), chunks())})
    assert list(tmp_path.iterdir()) == []


def test_read_npz_rejects_a_damaged_file(tmp_path):
    (tmp_path / "bad.npz").write_bytes(b"PK\x03\x04 broken")
    with pytest.raises(CorruptFileError, match=r"bad\.npz"):
        read_npz(tmp_path / "bad.npz")
