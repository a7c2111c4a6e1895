"""Run Alembic migrations programmatically (``sidewalk db upgrade`` and every command that
needs the database)."""

from __future__ import annotations

from pathlib import Path

from alembic.config import Config

from alembic import command
from server.settings import get_settings

# The repository root holds alembic/ (editable install), as the project layout requires.
ALEMBIC_DIR = Path(__file__).resolve().parents[2] / "alembic"


def alembic_config(url: str | None = None) -> Config:
    """An Alembic config pointing at ``alembic/`` and the database in force."""
    if not ALEMBIC_DIR.is_dir():
        msg = (
            f"Alembic scripts not found at {ALEMBIC_DIR}: "
            "install Sidewalk from a checkout (pip install -e .)"
        )
        raise RuntimeError(msg)
    cfg = Config()
    cfg.set_main_option("script_location", str(ALEMBIC_DIR))
    cfg.set_main_option("sqlalchemy.url", (url or get_settings().db_url).replace("%", "%%"))
    return cfg


def upgrade(revision: str = "head", url: str | None = None) -> None:
    """Bring the schema to ``revision``."""
    if url is None:
        get_settings().home.mkdir(parents=True, exist_ok=True)
    command.upgrade(alembic_config(url), revision)


def downgrade(revision: str = "-1", url: str | None = None) -> None:
    """Step the schema back to ``revision``."""
    command.downgrade(alembic_config(url), revision)


def current(url: str | None = None) -> str | None:
    """The revision the database is at (None when unmigrated)."""
    from alembic.runtime.migration import MigrationContext

    from server.db.engine import get_engine

    with get_engine(url).connect() as conn:
        return MigrationContext.configure(conn).get_current_revision()
