"""The `data` group: presets compose, splits are disjoint and complete, bad values name the key."""

from dataclasses import replace

import numpy as np
import pytest

from stewart.config.compose import compose
from stewart.data.spec import DataSpec, split_indices
from tests.data.conftest import SMOKE_DATA


@pytest.mark.parametrize(
    ("preset", "n", "storage"), [("paper", 100, "memory"), ("paper_100k", 100_000, "stream"), ("smoke", 12, "memory")]
)
def test_presets_compose_and_validate(preset, n, storage):
    spec = DataSpec.from_config(compose([f"data={preset}"]).data)
    assert (spec.n_trajectories, spec.storage) == (n, storage)
    assert spec.split == (0.7, 0.15, 0.15)


def test_splits_are_disjoint_complete_and_sized():
    splits = split_indices(100, (0.7, 0.15, 0.15), seed=0)
    assert [len(splits[s]) for s in ("train", "val", "test")] == [70, 15, 15]
    np.testing.assert_array_equal(np.sort(np.concatenate(list(splits.values()))), np.arange(100))
    assert not np.array_equal(splits["train"], split_indices(100, (0.7, 0.15, 0.15), seed=1)["train"])


@pytest.mark.parametrize(("window", "burn_in"), [(None, 4), (10, 10), (10, -1)])
def test_a_burn_in_needs_a_longer_window(spec, window, burn_in):
    with pytest.raises(ValueError, match=r"data\.burn_in"):
        replace(spec, window=window, burn_in=burn_in)


@pytest.mark.parametrize(
    ("key", "value"),
    [
        ("n_steps", 1),
        ("dt", 0.0),
        ("dt", -0.02),
        ("n_trajectories", 2),
        ("split", (0.7, 0.2, 0.2)),
        ("split", (1.0, 0.0, 0.0)),
        ("split", (0.7, -0.15, 0.45)),
        ("storage", "disk"),
        ("batch_size", 0),
        ("chunk_trajectories", 0),
        ("num_workers", -1),
        ("window", 0),
        ("window", 51),
    ],
)
def test_bad_data_config_values_name_the_key(key, value):
    with pytest.raises(ValueError, match=f"data.{key}"):
        replace(SMOKE_DATA, **{key: value})


def test_windows_need_materialised_samples():
    with pytest.raises(ValueError, match=r"data\.window needs data\.storage=memory"):
        replace(SMOKE_DATA, window=5, storage="stream")


def test_unknown_data_key_is_rejected():
    with pytest.raises(ValueError, match="n_traj"):
        DataSpec.from_config({"n_traj": 10})
