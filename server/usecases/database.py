"""The database every use case works on: migrated on first use, its problems made plain
(``sidewalk db``, and every command that needs the database)."""

from __future__ import annotations

from collections.abc import Iterator
from contextlib import contextmanager

from sqlalchemy.engine import Engine, make_url

from server.usecases.errors import InvalidInput, Unavailable


def shown_url(url: str) -> str:
    """The database URL with its password hidden, for messages."""
    try:
        return make_url(url).render_as_string(hide_password=True)
    except Exception:  # an unparsable URL is shown as given: it holds no parsed password
        return url


@contextmanager
def database_errors() -> Iterator[None]:
    """SQLAlchemy and Alembic failures as ``Unavailable`` naming the database URL (an
    unknown revision as ``InvalidInput``)."""
    from alembic.util.exc import CommandError
    from sqlalchemy.exc import SQLAlchemyError

    from server.settings import get_settings

    url = shown_url(get_settings().db_url)
    try:
        yield
    except CommandError as exc:  # Alembic: an unknown or unreachable revision
        raise InvalidInput(f"database {url}: {_first_line(exc)}") from exc
    except SQLAlchemyError as exc:
        raise Unavailable(
            f"database {url}: {_first_line(getattr(exc, 'orig', None) or exc)}; check "
            "SIDEWALK_DATABASE_URL and that the database server is running"
        ) from exc


def _first_line(exc: object) -> str:
    lines = str(exc).strip().splitlines()
    return lines[0] if lines else type(exc).__name__


def open_database() -> Engine:
    """Bring the schema to head (idempotent) and return the engine in force."""
    from server.db import migrate
    from server.db.engine import get_engine

    with database_errors():
        migrate.upgrade()
        return get_engine()


def upgrade(revision: str = "head") -> str | None:
    """Apply migrations up to ``revision``; returns the revision reached."""
    from server.db import migrate

    with database_errors():
        migrate.upgrade(revision)
        return migrate.current()


def downgrade(revision: str = "-1") -> str | None:
    """Revert migrations down to ``revision`` ('-1', 'base' or an id); returns the revision."""
    from server.db import migrate

    with database_errors():
        migrate.downgrade(revision)
        return migrate.current()


def current() -> tuple[str, str | None]:
    """The database URL in force (password hidden) and its revision (None: unmigrated)."""
    from server.db import migrate
    from server.settings import get_settings

    with database_errors():
        return shown_url(get_settings().db_url), migrate.current()
