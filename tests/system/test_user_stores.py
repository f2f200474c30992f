"""`make test` leaves the checkout's own stores alone: the check at the end of the run (tests/conftest.py) sees a
store written, created or removed, and names it."""

import os

from stewart.core.paths import PROJECT_ROOT
from tests.stores import changed, snapshot, user_stores


def test_the_checked_stores_are_the_checkouts_defaults(monkeypatch):
    monkeypatch.delenv("MLFLOW_TRACKING_URI", raising=False)  # an earlier test's mlflow.set_tracking_uri sets it
    names = {p.relative_to(PROJECT_ROOT).as_posix() for p in user_stores()}
    assert names == {"mlflow.db", "optuna.db", "mlartifacts"}


def test_a_store_written_created_or_removed_is_named(tmp_path):
    db, folder = tmp_path / "mlflow.db", tmp_path / "mlartifacts"
    before = snapshot((db, folder))
    db.write_bytes(b"x")
    created = snapshot((db, folder))
    assert changed(before, created) == [str(db)]
    (folder / "run").mkdir(parents=True)
    (folder / "run" / "model.pkl").write_bytes(b"m")
    os.utime(db, ns=(1, 1))
    assert changed(created, snapshot((db, folder))) == [str(db), str(folder)]
    assert changed(snapshot((db, folder)), snapshot((db, folder))) == []
    db.unlink()
    assert changed(created, snapshot((db, folder))) == [str(db), str(folder)]
