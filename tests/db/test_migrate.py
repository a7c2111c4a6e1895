"""Alembic is the only way the schema is created, and it goes both ways."""

from __future__ import annotations

from pathlib import Path

import pytest
from sqlalchemy import inspect

from server.db import migrate
from server.db.engine import get_engine
from tests.conftest import ON_POSTGRES, sqlite_only

TABLES = {
    "dataset",
    "bag",
    "baglabel",
    "scenario",
    "scenariolabel",
    "plannerconfig",
    "score",
    "learningsplit",
    "checkpoint",
    "playbackrun",
    "playbackstep",
    "apitoken",
    "annotation",
}


def test_upgrade_creates_schema_and_downgrade_removes_it(home: Path) -> None:
    migrate.upgrade()
    eng = get_engine()
    assert TABLES <= set(inspect(eng).get_table_names())
    assert migrate.current() == "0005"
    migrate.downgrade("base")
    assert not TABLES & set(inspect(eng).get_table_names())
    assert migrate.current() is None
    migrate.upgrade()
    assert TABLES <= set(inspect(eng).get_table_names())


def test_models_match_migrations(home: Path) -> None:
    """An autogenerate diff against the migrated database is empty (no unmigrated change)."""
    from alembic.autogenerate import compare_metadata
    from alembic.migration import MigrationContext
    from sqlmodel import SQLModel

    import server.db.models  # noqa: F401

    migrate.upgrade()
    with get_engine().connect() as conn:
        diff = compare_metadata(
            MigrationContext.configure(conn, opts={"compare_type": True}), SQLModel.metadata
        )
    assert diff == []


def test_foreign_keys_are_enforced(engine) -> None:  # noqa: ANN001
    """SQLite enforces them only with the pragma the engine sets on every connection."""
    from sqlalchemy.exc import IntegrityError
    from sqlmodel import Session

    from server.db.models import BagLabel

    with Session(engine) as session:
        session.add(BagLabel(bag_id=12345, label="x", t_start_s=0.0, t_end_s=1.0))
        with pytest.raises(IntegrityError):
            session.commit()


@sqlite_only("PRAGMA journal_mode is SQLite's; PostgreSQL has no such setting")
def test_sqlite_wal(engine) -> None:  # noqa: ANN001
    with engine.connect() as conn:
        assert conn.exec_driver_sql("PRAGMA journal_mode").scalar() == "wal"


@pytest.mark.skipif(not ON_POSTGRES, reason="PostgreSQL only: SQLite has no session time zone")
def test_postgres_sessions_are_utc(engine) -> None:  # noqa: ANN001
    """Aware datetimes go into zone-less timestamp columns as UTC whatever the server's zone
    (scripts/test.sh runs its cluster in America/Chicago to catch a shift)."""
    from datetime import UTC, datetime

    from sqlmodel import Session, select

    from server.db.models import Dataset

    with engine.connect() as conn:
        assert conn.exec_driver_sql("SHOW timezone").scalar() == "UTC"
    before = datetime.now(UTC).replace(tzinfo=None)
    with Session(engine) as session:
        session.add(Dataset(name="tz"))
        session.commit()
        stored = session.exec(select(Dataset)).one().created_at
    assert abs((stored.replace(tzinfo=None) - before).total_seconds()) < 60
