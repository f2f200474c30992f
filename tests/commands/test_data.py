"""`stewart-data`: it generates, reports on and exports the dataset of a composed config."""

import subprocess
import sys

import pytest


@pytest.mark.parametrize(
    ("overrides", "counts"),
    [
        (["data.n_trajectories=20", "seed=3"], "trajectories: 20 × 50 steps (train 14, val 3, test 3)"),
        (["trajectory=mixture", "data.n_steps=200"], "trajectories: 12 × 200 steps"),  # any family
    ],
)
def test_stewart_data_cli_generates_reports_and_exports(tmp_path, overrides, counts):
    out = tmp_path / "export"
    result = subprocess.run(
        [
            sys.executable,
            "-m",
            "stewart.commands.data",
            "data=smoke",
            *overrides,
            f"data.cache_dir={tmp_path / 'cache'}",
            f"data.export_dir={out}",
            f"hydra.run.dir={tmp_path / 'hydra'}",
        ],
        capture_output=True,
        text=True,
        check=True,
        timeout=300,
    )
    assert counts in result.stdout
    assert "stroke-limit acceptance:" in result.stdout
    assert "steps/s" in result.stdout
    assert "roll_rate" in result.stdout
    assert sorted(p.name for p in out.iterdir()) == ["test.npz", "train.npz", "val.npz"]
