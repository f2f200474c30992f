"""`stewart-evaluate`: Tables 7-9 of a run or an export, and what is missing named."""

import pytest

from stewart.commands import data as data_command
from stewart.commands import evaluate as evaluate_command
from stewart.config.compose import compose
from stewart.data.dataset import load_export
from stewart.model.checkpoints import load_model
from stewart.tracking.spec import LoggerSpec
from stewart.training.train import train
from tests.conftest import logged_runs, run_command, smoke


def test_evaluate_cli_prints_tables_7_to_9_for_a_run_and_an_export(store, tmp_path, monkeypatch, capsys):
    cfg = smoke(store, f"data.export_dir={tmp_path / 'export'}")
    train(cfg)
    run_id = logged_runs(cfg).iloc[-1].run_id
    run_command(data_command.main, monkeypatch, "experiment=smoke", *store, f"data.export_dir={tmp_path / 'export'}")
    logger = [a for a in store if a.startswith("logger.")]
    capsys.readouterr()
    export = tmp_path / "export" / "test.npz"
    run_command(evaluate_command.main, monkeypatch, f"run={run_id}", f"dataset={export}", f"out={tmp_path / 'tables'}",
                *logger)  # fmt: skip
    out = capsys.readouterr().out
    assert "paper_rmse" in out
    assert "yaw" in out
    assert (tmp_path / "tables" / "tables_7_9.csv").is_file()
    inputs, _, dt = load_export(tmp_path / "export" / "test.npz")
    assert inputs.shape[2] == 18
    assert dt == pytest.approx(0.02)


def test_evaluate_names_what_is_missing(store, tmp_path):
    logger = LoggerSpec.from_config(compose(store).logger)
    with pytest.raises(LookupError, match="no MLflow run 'abc123'"):
        load_model("abc123", logger)
    with pytest.raises(FileNotFoundError, match="no checkpoint file"):
        load_model(str(tmp_path / "missing.ckpt"), logger)
    with pytest.raises(FileNotFoundError, match="no dataset file"):
        load_export(tmp_path / "missing.npz")
    bad = tmp_path / "bad.npz"
    import numpy as np

    np.savez(
        bad,
        inputs=np.zeros((1, 3, 18)),
        targets=np.zeros((1, 3, 18)),
        t=np.arange(3) * 0.02,
        input_names=np.array(["a"] * 18),
        target_names=np.array(["b"] * 18),
    )
    with pytest.raises(ValueError, match="expected"):
        load_export(bad)


def test_evaluate_takes_a_registered_model_as_its_source_run(store, monkeypatch, capsys):
    from stewart.deploy.registry import register

    cfg = smoke(store)
    train(cfg)
    run_id = str(logged_runs(cfg).iloc[-1].run_id)
    register(LoggerSpec.from_config(cfg.logger), run_id, "stewart-fk", "champion")
    logger = [a for a in store if a.startswith("logger.")]
    capsys.readouterr()

    def tables(run: str) -> str:
        run_command(evaluate_command.main, monkeypatch, f"run={run}", *logger)
        out = capsys.readouterr().out
        return out[out.index("unit") :]

    by_uri = tables("models:/stewart-fk@champion")
    assert "paper_rmse" in by_uri
    assert by_uri == tables(run_id)  # the same tables as its source run's
