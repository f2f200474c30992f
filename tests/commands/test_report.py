"""`stewart-report`: a logger override picks the store the report reads, wherever it comes, and an option the
report would ignore exits 2 naming both flags."""

import mlflow
import pytest

from stewart.commands.report import main as report_main


def test_a_logger_override_picks_the_store_the_report_reads(sweep_store, monkeypatch):
    monkeypatch.delenv("MLFLOW_TRACKING_URI", raising=False)
    uri = f"sqlite:///{sweep_store / 'mlflow.db'}"
    mlflow.set_tracking_uri(f"sqlite:///{sweep_store / 'elsewhere.db'}")  # not the store the override names
    report_main(["--study", "ablation_loss", "--out", str(sweep_store / "out"), f"logger.tracking_uri={uri}"])
    text = (sweep_store / "out" / "ablations.md").read_text()
    assert f"- tracking uri: {uri}" in text
    assert "- studies: ablation_loss (4 runs)" in text


@pytest.mark.parametrize(
    ("argv", "message"),
    [
        (["--best", "--rate-gate"], "argument --rate-gate: not allowed with argument --best"),
        (["--study", "ablation_loss", "--nr-filter"], "argument --nr-filter: not allowed with argument --study"),
        (["--run", "abc", "--rate-gate"], "--run goes with --generalization, not with --rate-gate"),
        (["--reference", "abc", "--best"], "--reference goes with the ablations report, not with --best"),
        (["--best-run", "abc"], "--best-run goes with --best: add it"),
        (["--register-champion", "--data-scale"], "--register-champion goes with --best, not with --data-scale"),
    ],
)
def test_an_option_the_report_would_ignore_exits_2_naming_both_flags(argv, message, capsys):
    with pytest.raises(SystemExit) as stop:
        report_main(argv)
    assert stop.value.code == 2
    assert message in capsys.readouterr().err


def test_overrides_may_follow_best(sweep_store, monkeypatch, capsys):
    monkeypatch.delenv("MLFLOW_TRACKING_URI", raising=False)
    uri = f"sqlite:///{sweep_store / 'mlflow.db'}"
    with pytest.raises(SystemExit):  # the store the override names has no best run, and says so
        report_main(["--best", f"logger.tracking_uri={uri}", "--out", str(sweep_store / "out")])
    assert f"no finished experiment=best run in {uri}" in capsys.readouterr().err
