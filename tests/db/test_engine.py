"""What the engine guarantees on either backend (SQLite here, PostgreSQL in the second pass)."""

from __future__ import annotations

import math
from datetime import UTC, datetime

import pytest
from sqlalchemy.exc import IntegrityError
from sqlmodel import Session, select

from server.db.engine import json_dumps, make_engine
from server.db.models import BagLabel, Checkpoint, Dataset
from tests.conftest import ON_POSTGRES, sqlite_only


def test_foreign_keys_are_enforced(engine) -> None:  # noqa: ANN001
    """SQLite enforces them only with the pragma the engine sets on every connection."""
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
    with engine.connect() as conn:
        assert conn.exec_driver_sql("SHOW timezone").scalar() == "UTC"
    before = datetime.now(UTC).replace(tzinfo=None)
    with Session(engine) as session:
        session.add(Dataset(name="tz"))
        session.commit()
        stored = session.exec(select(Dataset)).one().created_at
    assert abs((stored.replace(tzinfo=None) - before).total_seconds()) < 60


def test_non_finite_floats_in_json_columns_are_stored_as_null(engine) -> None:  # noqa: ANN001
    """PostgreSQL's json refuses Infinity and NaN; both backends store null instead."""
    with Session(engine) as session:
        ds = Dataset(name="d")
        session.add(ds)
        session.commit()
        session.refresh(ds)
        assert ds.id is not None
        metrics = {"val": {"mean_m": math.inf, "median_m": 1.5}, "loss": [math.nan, 0.25]}
        session.add(
            Checkpoint(
                name="c",
                kind="bc",
                dataset_id=ds.id,
                path="c.pt",
                config={},
                code_version="x",
                metrics=metrics,
            )
        )
        session.commit()
    with Session(engine) as session:
        stored = session.exec(select(Checkpoint)).one().metrics
    assert stored == {"val": {"mean_m": None, "median_m": 1.5}, "loss": [None, 0.25]}


def test_json_dumps_is_plain_json_for_finite_values() -> None:
    assert json_dumps({"a": [1, 2.5, "x", None, True]}) == '{"a": [1, 2.5, "x", null, true]}'
    assert json_dumps((-math.inf,)) == "[null]"


@pytest.mark.skipif(not ON_POSTGRES, reason="PostgreSQL only: libpq's options parameter")
def test_postgres_options_in_the_url_are_kept(engine) -> None:  # noqa: ANN001
    """The UTC session zone is added to any ``options`` the lab's URL already carries."""
    url = engine.url.update_query_dict({"options": "-c work_mem=7MB"})
    other = make_engine(url.render_as_string(hide_password=False))
    try:
        with other.connect() as conn:
            assert conn.exec_driver_sql("SHOW work_mem").scalar() == "7MB"
            assert conn.exec_driver_sql("SHOW timezone").scalar() == "UTC"
    finally:
        other.dispose()
