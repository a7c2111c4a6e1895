"""Alembic is the only way the schema is created, and it goes both ways."""

from __future__ import annotations

from pathlib import Path

from sqlalchemy import inspect

from server.db import migrate
from server.db.engine import get_engine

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
