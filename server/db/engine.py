"""The SQLAlchemy engine and sessions, built from the settings."""

from __future__ import annotations

import json
import math
import os
import weakref
from collections.abc import Iterator
from contextlib import contextmanager
from functools import lru_cache
from typing import Any

from sqlalchemy import event
from sqlalchemy.engine import Engine, make_url
from sqlalchemy.engine.interfaces import DBAPIConnection
from sqlalchemy.pool import ConnectionPoolEntry
from sqlmodel import Session, create_engine

from server.settings import get_settings

# Every engine made here, so a forked child can drop the pooled connections it inherited:
# two processes sharing one PostgreSQL connection corrupt its protocol stream.
_ENGINES: weakref.WeakSet[Engine] = weakref.WeakSet()


def _forget_inherited_connections() -> None:
    for engine in list(_ENGINES):
        engine.dispose(close=False)  # close=False: the parent still owns those sockets


os.register_at_fork(after_in_child=_forget_inherited_connections)


def _json_without_non_finite(value: Any) -> Any:
    if isinstance(value, float):
        return value if math.isfinite(value) else None
    if isinstance(value, dict):
        return {k: _json_without_non_finite(v) for k, v in value.items()}
    if isinstance(value, list | tuple):
        return [_json_without_non_finite(v) for v in value]
    return value


def json_dumps(value: Any) -> str:
    """JSON for the JSON columns, with inf and NaN written as null.

    PostgreSQL refuses the ``Infinity``/``NaN`` that ``json.dumps`` writes by default (and
    SQLite would keep them), so both backends store null: the convention of the API's JSON too.
    """
    try:
        return json.dumps(value, allow_nan=False)
    except ValueError:
        return json.dumps(_json_without_non_finite(value), allow_nan=False)


# Callers count what an ``INSERT … ON CONFLICT DO NOTHING`` wrote from ``rowcount``, which
# SQLAlchemy leaves at -1 for INSERTs on PostgreSQL unless asked to keep the driver's count.
_EXECUTION_OPTIONS = {"preserve_rowcount": True}


def make_engine(url: str) -> Engine:
    """An engine for ``url``; SQLite gets WAL and foreign keys, as the schema relies on both."""
    common: dict[str, Any] = {
        "execution_options": _EXECUTION_OPTIONS,
        "json_serializer": json_dumps,
    }
    if url.startswith("sqlite"):
        engine = create_engine(
            url, connect_args={"check_same_thread": False, "timeout": 30}, **common
        )

        @event.listens_for(engine, "connect")
        def _sqlite_pragmas(dbapi_conn: DBAPIConnection, _record: ConnectionPoolEntry) -> None:
            cur = dbapi_conn.cursor()
            cur.execute("PRAGMA journal_mode=WAL")
            cur.execute("PRAGMA foreign_keys=ON")
            cur.execute("PRAGMA synchronous=NORMAL")
            cur.close()

    elif url.startswith("postgresql"):
        # The timestamp columns hold UTC wall-clock times without a zone (as on SQLite); a
        # session in the server's own zone would shift every aware datetime on the way in.
        given = make_url(url).query.get("options") or ()
        options = " ".join([*([given] if isinstance(given, str) else given), "-c timezone=UTC"])
        engine = create_engine(url, pool_pre_ping=True, connect_args={"options": options}, **common)
    else:
        engine = create_engine(url, pool_pre_ping=True, **common)
    _ENGINES.add(engine)
    return engine


@lru_cache(maxsize=4)
def get_engine(url: str | None = None) -> Engine:
    """The engine for ``url`` (default: the settings' database), created once per URL."""
    settings = get_settings()
    if url is None:
        settings.home.mkdir(parents=True, exist_ok=True)
    return make_engine(url or settings.db_url)


def reset_engines() -> None:
    """Close the pooled connections of every engine made here and forget ``get_engine``'s.

    For a switch of database within one process (tests do it per test), since a PostgreSQL
    database cannot be dropped while a pool still holds connections to it.
    """
    get_engine.cache_clear()
    for engine in list(_ENGINES):
        engine.dispose()


@contextmanager
def session_scope(engine: Engine | None = None) -> Iterator[Session]:
    """A session that commits on success and rolls back on any error."""
    with Session(engine or get_engine()) as session:
        try:
            yield session
            session.commit()
        except BaseException:
            session.rollback()
            raise
