"""Shared fixtures: an isolated SIDEWALK_HOME with a migrated database per test.

The database is SQLite inside the home, or, when ``SIDEWALK_TEST_DATABASE_URL`` names a
PostgreSQL server (``scripts/test.sh`` starts a throwaway one), a fresh database there per
test, created through that URL (its role needs CREATEDB) and dropped afterwards.
"""

from __future__ import annotations

import os
import secrets
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path

import pytest
from sqlalchemy import create_engine
from sqlalchemy.engine import Engine, make_url
from sqlalchemy.pool import NullPool

SHARED_REAL = Path(__file__).resolve().parents[2] / "shared" / "data" / "real"
REAL_BAG = SHARED_REAL / "jackal_odom_robot_localization_test2.bag"

# The admin URL of the PostgreSQL server the tests run against (None: SQLite).
TEST_DATABASE_URL: str | None = os.environ.get("SIDEWALK_TEST_DATABASE_URL") or None
ON_POSTGRES = TEST_DATABASE_URL is not None


def sqlite_only(why: str) -> pytest.MarkDecorator:
    """Skip a test on PostgreSQL; ``why`` says what makes it specific to SQLite."""
    return pytest.mark.skipif(ON_POSTGRES, reason=f"SQLite only: {why}")


_admin: Engine | None = None


def _admin_engine() -> Engine:
    """Autocommit, as CREATE/DROP DATABASE cannot run inside a transaction; no pool, so no
    idle connection outlives a statement."""
    global _admin
    if _admin is None:
        assert TEST_DATABASE_URL is not None
        _admin = create_engine(TEST_DATABASE_URL, isolation_level="AUTOCOMMIT", poolclass=NullPool)
    return _admin


def _reset_caches() -> None:
    from server.db.engine import reset_engines
    from server.settings import get_settings

    get_settings.cache_clear()
    reset_engines()


def create_database(template: str | None = None, name: str | None = None) -> str:
    """A new PostgreSQL database (empty, or a copy of the database ``template``, which must
    have no open connection) named ``name`` (default: a random one); returns its URL."""
    name = name or f"sw_t_{secrets.token_hex(6)}"
    sql = f'CREATE DATABASE "{name}"' + (f' TEMPLATE "{template}"' if template else "")
    with _admin_engine().connect() as conn:
        conn.exec_driver_sql(sql)
    assert TEST_DATABASE_URL is not None
    return make_url(TEST_DATABASE_URL).set(database=name).render_as_string(hide_password=False)


def drop_database(url: str) -> None:
    """Drop the database of ``url``; FORCE ends any connection a test left open."""
    _reset_caches()
    name = make_url(url).database
    with _admin_engine().connect() as conn:
        conn.exec_driver_sql(f'DROP DATABASE IF EXISTS "{name}" WITH (FORCE)')


@contextmanager
def isolated_database(mp: pytest.MonkeyPatch) -> Iterator[str | None]:
    """Point SIDEWALK_DATABASE_URL at a fresh database for the duration (PostgreSQL), or
    unset it so the database is SQLite inside SIDEWALK_HOME; yields the URL (None: SQLite)."""
    if not ON_POSTGRES:
        mp.delenv("SIDEWALK_DATABASE_URL", raising=False)
        yield None
        return
    url = create_database()
    mp.setenv("SIDEWALK_DATABASE_URL", url)
    try:
        yield url
    finally:
        drop_database(url)


@pytest.fixture
def home(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> Iterator[Path]:
    """A fresh SIDEWALK_HOME (and database: SQLite inside it, or PostgreSQL) for one test."""
    h = tmp_path / "home"
    monkeypatch.setenv("SIDEWALK_HOME", str(h))
    with isolated_database(monkeypatch):
        _reset_caches()
        yield h
        _reset_caches()


@pytest.fixture
def engine(home: Path):  # noqa: ANN201
    """The migrated engine of ``home``."""
    from server.db import migrate
    from server.db.engine import get_engine

    migrate.upgrade()
    return get_engine()


@pytest.fixture
def real_bag() -> Path:
    """The real Jackal bag from ../shared/data/real (skips where ../shared is absent)."""
    if not REAL_BAG.is_file():
        pytest.skip(
            f"real bag not available: {REAL_BAG} is absent (../shared is not beside this checkout)"
        )
    return REAL_BAG
