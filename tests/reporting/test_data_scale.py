"""data_scale.md: each model's curve against data, its slope from the runs' own metrics, and its cost."""

import numpy as np
import pandas as pd
import pytest

from stewart.commands.report import main as report_main
from stewart.tracking.queries import study_runs as find_runs
from tests.reporting.conftest import assert_asks_for_its_study


def test_the_data_scale_report_fits_each_models_curve_and_weighs_its_cost(tmp_path, report_store):
    from stewart.study.spec import SweepSpec
    from stewart.study.sweep import run_sweep

    store = report_store
    out = tmp_path / "out"
    assert_asks_for_its_study("data-scale", out, store)  # no study yet
    smoke = ("experiment=smoke", "trainer.max_steps=6", "trainer.max_epochs=100", "trainer.val_every_n_steps=3")
    spec = SweepSpec(
        study="data_scale",
        sampler="grid",
        metric="val/mse/pose",
        space={"model": ["mlp", "lstm"], "data.n_trajectories": [12, 24]},
        seeds=(0, 1),
        overrides=smoke,
    )
    run_sweep(spec, f"sqlite:///{tmp_path / 'optuna.db'}", extra=store)
    report_main(["data-scale", "--out", str(out), *store])
    text = (out / "data_scale.md").read_text()
    summary = pd.read_csv(out / "data_scale.csv")
    assert len(summary) == 2 * 2 * 4  # model × size × quantity
    assert set(summary["seeds"]) == {2}
    runs = find_runs("data_scale")
    assert len(runs) == 8
    assert "8 of its 8 grid points have finished runs in this store." in text
    lstm_small = runs[(runs["params.model.name"] == "lstm") & (runs["params.data.n_trajectories"] == "12")]
    position = summary[(summary.model == "lstm") & (summary.trajectories == 12) & (summary.quantity == "position")]
    assert position["mean"].iloc[0] == pytest.approx(lstm_small["metrics.test/rmse/position"].mean(), rel=1e-5)
    # the slope from the runs' own metrics: attitude pooled over roll, pitch and yaw (root mean square of the
    # channels' RMSE), averaged over seeds, and the line through two sizes, by hand
    mlp = runs[runs["params.model.name"] == "mlp"]
    per_run = np.sqrt(sum(mlp[f"metrics.test/rmse/{c}"].astype(float) ** 2 for c in ("roll", "pitch", "yaw")) / 3)
    mean = per_run.groupby(mlp["params.data.n_trajectories"].astype(int)).mean()
    slope = (np.log10(mean[24]) - np.log10(mean[12])) / (np.log10(24) - np.log10(12))
    assert float(attitude_slope(text, "mlp")) == pytest.approx(slope, abs=0.006)
    for needle in ("## data_scale:", "![data_scale](data_scale.png)", "**Conclusion.** The LSTM", "step latency"):
        assert needle in text
    header = dict(line[2:].split(": ", 1) for line in text.splitlines() if line.startswith("- ") and ": " in line)
    assert header["presets"] == "smoke"  # a smoke study says so
    assert "trainer.max_steps=6" in header["overrides every run shares"].split()
    assert {"data.n_trajectories", "model.name", "seed"} <= set(header["overrides that differ across runs"].split(", "))
    for run_id in runs.run_id:
        assert run_id in text
    assert (out / "data_scale.png").is_file()


def attitude_slope(text: str, model: str) -> str:
    """The attitude cell of a model's row in the report's slope table (the table whose rows have 5 cells)."""
    rows = [line.strip("| ").split(" | ") for line in text.splitlines() if line.startswith(f"| {model} | ")]
    return next(cells[2] for cells in rows if len(cells) == 5)
