"""What the report tests share: a scratch store, and a report that asks for its study while the store has none."""

import pytest

from stewart.commands.report import main as report_main
from tests.conftest import NO_FIGURES, copy_of


@pytest.fixture
def report_store(tmp_path, monkeypatch, blank_store) -> list[str]:
    """Overrides for a store, artifacts and data cache of the test's own (the environment's store set aside),
    whose runs draw no figures (the reports draw their own)."""
    monkeypatch.delenv("MLFLOW_TRACKING_URI", raising=False)
    return [
        f"logger.tracking_uri={copy_of(blank_store, tmp_path / 'mlflow.db')}",
        f"logger.artifact_location={tmp_path / 'a'}",
        f"data.cache_dir={tmp_path / 'cache'}",
        NO_FIGURES,
    ]


def assert_asks_for_its_study(report: str, out, store: list[str]) -> None:
    """`stewart-report <report>` on a store without its study exits 2 (its line says which sweep to run)."""
    with pytest.raises(SystemExit) as exit_info:
        report_main([report, "--out", str(out), *store])
    assert exit_info.value.code == 2
