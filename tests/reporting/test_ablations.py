"""ablations.md: Tables 3, 4 and 7-9 from the studies' runs, the paper beside, provenance, reproducible bytes."""

import mlflow
import pytest

from stewart.commands.report import main as report_main
from stewart.reporting.ablations import build_report, table_3
from stewart.tracking.queries import study_runs as find_runs
from tests.conftest import copy_of


def test_table_3_aggregates_seeds_and_sets_the_paper_beside(sweep_store):
    t3 = table_3(find_runs("ablation_arch"))
    assert list(t3[["layers", "units"]].itertuples(index=False, name=None)) == [(1, 32), (3, 32)]
    one = t3.iloc[0]
    assert one["seeds"] == 2
    assert one["val loss (normalised)"] == "0.0015 ± 0.00071"  # 1e-3 and 2e-3
    assert one["paper val MSE"] == "8.56e-05"
    assert t3.iloc[1]["paper s/epoch (GPU)"] == "1.05"


def test_report_has_provenance_tables_figures_and_is_reproducible(sweep_store):
    first = build_report(sweep_store / "out1", ["ablation_arch", "ablation_loss"])
    second = build_report(sweep_store / "out2", ["ablation_arch", "ablation_loss"])
    text = first.read_text()
    for needle in (
        "- date: ",
        "- machine: ",
        "- git commit: ",
        "- studies: ablation_arch (4 runs)",
        "- MLflow runs: ",
    ):
        assert needle in text
    for _, run in find_runs("ablation_arch").iterrows():
        assert f"{run['tags.mlflow.runName']} ({run.run_id})" in text  # each trial by the name the UI shows
    assert "## Table 3" in text
    assert "## Table 4" in text
    assert "## Tables 7–9" in text
    assert "| position | 0.001 | 0.00302 |" in text
    assert "| A | 1 : 0.1 : 0.01 | 2 |" in text  # the weights the runs logged
    files = sorted(p.name for p in first.parent.iterdir())
    assert {"table3.csv", "table4.csv", "tables_7_9.csv", "mse_vs_layers.png", "reference_pose.png"} <= set(files)
    for name in files:
        a, b = (first.parent / name).read_bytes(), (second.parent / name).read_bytes()
        if name == "ablations.md":
            a, b = (b"\n".join(x for x in t.splitlines() if not x.startswith(b"- date:")) for t in (a, b))
        assert a == b, name


def test_a_store_without_the_studies_says_so(tmp_path, blank_store):
    mlflow.set_tracking_uri(copy_of(blank_store, tmp_path / "empty.db"))
    text = build_report(tmp_path / "out", ["ablation_arch"]).read_text()
    assert "No finished runs" in text


def test_runs_of_an_older_metric_layout_are_named_not_a_traceback(tmp_path, capsys):
    uri = f"sqlite:///{tmp_path / 'old.db'}"
    mlflow.set_tracking_uri(uri)
    client = mlflow.MlflowClient()
    experiment = client.create_experiment("stewart", artifact_location=(tmp_path / "art").as_uri())
    old = client.create_run(experiment, tags={"study": "ablation_loss", "experiment_preset": "paper"}).info.run_id
    client.log_param(old, "loss.name", "B")
    client.log_metric(old, "test/mse_pose", 1e-5)  # the metric's name before test/mse/<group>
    client.set_terminated(old)
    with pytest.raises(ValueError, match=f"Table 4 needs 'test/mse/pose', which run\\(s\\) {old} lack"):
        build_report(tmp_path / "out", ["ablation_loss"])
    with pytest.raises(SystemExit) as exit_info:
        report_main(["ablations", "--study", "ablation_loss", "--out", str(tmp_path / "out"), "--tracking-uri", uri])
    assert exit_info.value.code == 2
    assert "older version of stewart" in capsys.readouterr().err
    assert not (tmp_path / "out").exists()  # nothing half-written
