"""`stewart-report <report>`: a logger override picks the store the report reads, wherever it comes; an option of
another report exits 2 naming the report it goes with; the reports are the catalog's, each with its builder."""

import mlflow
import pytest

from stewart.commands.report import main as report_main
from stewart.reporting.catalog import REPORTS


def test_a_logger_override_picks_the_store_the_report_reads(sweep_store, monkeypatch):
    monkeypatch.delenv("MLFLOW_TRACKING_URI", raising=False)
    uri = f"sqlite:///{sweep_store / 'mlflow.db'}"
    mlflow.set_tracking_uri(f"sqlite:///{sweep_store / 'elsewhere.db'}")  # not the store the override names
    report_main(
        ["ablations", "--study", "ablation_loss", "--out", str(sweep_store / "out"), f"logger.tracking_uri={uri}"]
    )
    text = (sweep_store / "out" / "ablations.md").read_text()
    assert f"- tracking uri: {uri}" in text
    assert "- studies: ablation_loss (4 runs)" in text


@pytest.mark.parametrize(
    ("argv", "message"),
    [
        (["best", "rate-gate"], "one report a call: rate-gate is a second one"),
        (
            ["rate-gate", "--run", "abc"],
            "--run is not an option of rate-gate: it goes with stewart-report generalization",
        ),
        (["best", "--reference", "abc"], "--reference is not an option of best: it goes with stewart-report ablations"),
        (["--best-run", "abc"], "--best-run comes after its report: stewart-report best --best-run …"),
        (
            ["data-scale", "--register-champion"],
            "--register-champion is not an option of data-scale: it goes with stewart-report best",
        ),
        (["--rate-gate"], "--rate-gate is a report now, not a flag: stewart-report rate-gate"),
        (["tables"], "argument report: invalid choice: 'tables' (choose from 'ablations', 'best',"),
        ([], "the following arguments are required: report"),
    ],
)
def test_an_option_or_a_report_it_does_not_know_exits_2_naming_it(argv, message, capsys):
    with pytest.raises(SystemExit) as stop:
        report_main(argv)
    assert stop.value.code == 2
    assert message in capsys.readouterr().err


def test_overrides_may_follow_the_report(sweep_store, monkeypatch, capsys):
    monkeypatch.delenv("MLFLOW_TRACKING_URI", raising=False)
    uri = f"sqlite:///{sweep_store / 'mlflow.db'}"
    with pytest.raises(SystemExit):  # the store the override names has no best run, and says so
        report_main(["best", f"logger.tracking_uri={uri}", "--out", str(sweep_store / "out")])
    assert f"no finished experiment=best run in {uri}" in capsys.readouterr().err


def test_the_command_lists_every_report_of_the_catalog_and_each_builder_loads(capsys):
    with pytest.raises(SystemExit) as stop:
        report_main(["--help"])
    assert stop.value.code == 0
    listed = capsys.readouterr().out
    for report in REPORTS.values():
        assert f"  {report.name} " in listed
        assert callable(report.load())
