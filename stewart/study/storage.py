"""The Optuna storage every sweep worker shares: heartbeats that tell a dead worker's trials, its tables built
once however many hosts open a fresh database, and sqlite made safe for workers claiming trials at once."""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import optuna
import sqlalchemy
from optuna.trial import FrozenTrial

from stewart.tracking.store import database_lock

TRIAL_HEARTBEAT_S = 60  # Optuna trial heartbeat; a trial silent for GRACE_BEATS of them is a dead worker's


GRACE_BEATS = 3


def open_storage(
    url: str,
    heartbeat_s: int = TRIAL_HEARTBEAT_S,
    on_dead: Callable[[optuna.Study, FrozenTrial], None] | None = None,
) -> optuna.storages.RDBStorage:
    """An Optuna RDB storage (sqlite, PostgreSQL, …) with heartbeats every `heartbeat_s` seconds, so dead
    workers' trials are reclaimed; `on_dead` is called with each trial failed for its stale heartbeat."""
    with database_lock(url, "create"):  # the storage builds a fresh database's tables as it opens
        storage = optuna.storages.RDBStorage(
            url,
            heartbeat_interval=heartbeat_s,
            grace_period=GRACE_BEATS * heartbeat_s,
            heartbeat_stale_trial_callback=on_dead,
        )
    if storage.engine.name == "sqlite":
        _serialise_sqlite(storage.engine)
    return storage


def _serialise_sqlite(engine: sqlalchemy.engine.Engine) -> None:
    """Make every sqlite transaction take the write lock when it begins.

    pysqlite opens a transaction only at the first write and sqlite ignores SELECT … FOR UPDATE, so
    two workers could both read a trial as WAITING and both claim it. BEGIN IMMEDIATE (SQLAlchemy's
    pysqlite recipe) makes the read and the write one atomic step; the busy timeout lets the other
    worker wait its turn instead of failing.
    """

    @sqlalchemy.event.listens_for(engine, "connect")
    def _autocommit_driver(dbapi_connection: Any, _record: Any) -> None:
        dbapi_connection.isolation_level = None  # SQLAlchemy, not the driver, emits BEGIN
        dbapi_connection.execute("PRAGMA busy_timeout = 60000")

    @sqlalchemy.event.listens_for(engine, "begin")
    def _begin_immediate(connection: sqlalchemy.engine.Connection) -> None:
        connection.exec_driver_sql("BEGIN IMMEDIATE")

    engine.dispose()  # pooled connections were opened before the hooks
