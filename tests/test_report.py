"""The report: Tables 3, 4 and 7-9 from MLflow runs, the paper beside, provenance, reproducible bytes."""

import mlflow
import pandas as pd
import pytest

from stewart.data import TARGET_NAMES
from stewart.report import build_report, mean_sd, table_3
from stewart.report import study_runs as find_runs


@pytest.fixture
def store(tmp_path):
    """A store holding a parent and child runs as stewart-sweep leaves them, without training anything."""
    mlflow.set_tracking_uri(f"sqlite:///{tmp_path / 'mlflow.db'}")
    experiment = mlflow.create_experiment("stewart", artifact_location=(tmp_path / "art").as_uri())
    client = mlflow.MlflowClient()
    figure = tmp_path / "figure.png"
    figure.write_bytes(b"\x89PNG fake")
    for study, cells in (("ablation_arch", [(1, 32), (3, 32)]), ("ablation_loss", [(3, 32)])):
        parent = client.create_run(experiment, tags={"study": study, "experiment_preset": "sweep"})
        client.set_terminated(parent.info.run_id)
        for layers, units in cells:
            for seed in (0, 1):
                for scheme in ("B",) if study == "ablation_arch" else ("A", "B"):
                    run = client.create_run(
                        experiment,
                        tags={"study": study, "experiment_preset": "paper", "mlflow.parentRunId": parent.info.run_id},
                    )
                    rid = run.info.run_id
                    params = {"model.num_layers": layers, "model.hidden_size": units, "loss.name": scheme, "seed": seed}
                    for key, value in params.items():
                        client.log_param(rid, key, value)
                    scale = layers * (1 + seed)
                    metrics = {
                        "val/best_loss": 1e-3 * scale,
                        "test/mse/pose": 1e-5 * scale,
                        "test/mse/velocity": 2e-5 * scale,
                        "test/mse/acceleration": 3e-5 * scale,
                        "test/median_epoch_time_s": 0.4,
                        **{f"test/rmse/{c}": 0.001 for c in (*TARGET_NAMES, "position")},
                        **{f"test/max_error/{c}": 0.002 for c in (*TARGET_NAMES, "position")},
                    }
                    for step in range(3):
                        client.log_metric(rid, "val/loss", 1e-2 / (step + 1), step=20 * step)
                        client.log_metric(rid, "epoch", 6 * step, step=20 * step)
                    for key, value in metrics.items():
                        client.log_metric(rid, key, value)
                    for name in ("loss_curve.png", "pose.png", "velocity_acceleration.png"):
                        client.log_artifact(rid, str(figure))
                        client.log_artifact(rid, str(_renamed(figure, name)))
                    client.set_terminated(rid)
    return tmp_path


def _renamed(path, name):
    target = path.with_name(name)
    target.write_bytes(path.read_bytes())
    return target


def test_mean_and_sample_sd_over_seeds():
    assert mean_sd(pd.Series([1.0, 3.0])) == "2 ± 1.4"
    assert mean_sd(pd.Series([5e-6])) == "5e-06"


def test_only_child_runs_count(store):
    assert len(find_runs("ablation_arch")) == 4
    assert len(find_runs("ablation_loss")) == 4


def test_table_3_aggregates_seeds_and_sets_the_paper_beside(store):
    t3 = table_3(find_runs("ablation_arch"))
    assert list(t3[["layers", "units"]].itertuples(index=False, name=None)) == [(1, 32), (3, 32)]
    one = t3.iloc[0]
    assert one["seeds"] == 2
    assert one["val loss (normalised)"] == "0.0015 ± 0.00071"  # 1e-3 and 2e-3
    assert one["paper val MSE"] == "8.56e-05"
    assert t3.iloc[1]["paper s/epoch (GPU)"] == "1.05"


def test_report_has_provenance_tables_figures_and_is_reproducible(store):
    first = build_report(["ablation_arch", "ablation_loss"], store / "out1")
    second = build_report(["ablation_arch", "ablation_loss"], store / "out2")
    text = first.read_text()
    for needle in (
        "- date: ",
        "- machine: ",
        "- git commit: ",
        "- studies: ablation_arch (4 runs)",
        "- MLflow run ids: ",
    ):
        assert needle in text
    for name in find_runs("ablation_arch")["run_id"]:
        assert name in text
    assert "## Table 3" in text
    assert "## Table 4" in text
    assert "## Tables 7–9" in text
    assert "| position | 0.001 | 0.00302 |" in text
    files = sorted(p.name for p in first.parent.iterdir())
    assert {"table3.csv", "table4.csv", "tables_7_9.csv", "mse_vs_layers.png", "reference_pose.png"} <= set(files)
    for name in files:
        a, b = (first.parent / name).read_bytes(), (second.parent / name).read_bytes()
        if name == "ablations.md":
            a, b = (b"\n".join(x for x in t.splitlines() if not x.startswith(b"- date:")) for t in (a, b))
        assert a == b, name


def test_a_store_without_the_studies_says_so(tmp_path):
    mlflow.set_tracking_uri(f"sqlite:///{tmp_path / 'empty.db'}")
    text = build_report(["ablation_arch"], tmp_path / "out").read_text()
    assert "No finished runs" in text
