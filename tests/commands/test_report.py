"""`stewart-report`: a logger override picks the store the report reads."""

import mlflow

from stewart.commands.report import main as report_main


def test_a_logger_override_picks_the_store_the_report_reads(sweep_store, monkeypatch):
    monkeypatch.delenv("MLFLOW_TRACKING_URI", raising=False)
    uri = f"sqlite:///{sweep_store / 'mlflow.db'}"
    mlflow.set_tracking_uri(f"sqlite:///{sweep_store / 'elsewhere.db'}")  # not the store the override names
    report_main(["--study", "ablation_loss", "--out", str(sweep_store / "out"), f"logger.tracking_uri={uri}"])
    text = (sweep_store / "out" / "ablations.md").read_text()
    assert f"- tracking uri: {uri}" in text
    assert "- studies: ablation_loss (4 runs)" in text
