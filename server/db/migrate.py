"""Run Alembic migrations programmatically (``sidewalk db upgrade`` and every command that
needs the database)."""

from __future__ import annotations

from pathlib import Path

from alembic.config import Config

from alembic import command
from server.settings import get_settings

_HERE = Path(__file__).resolve().parent
# The migration scripts' home is the top-level alembic/ of a checkout, where revisions are
# written; a built wheel carries that folder inside the package as server/db/migrations
# (setup.py maps it there), because nothing outside the package is installed.
INSTALLED_DIR = _HERE / "migrations"
CHECKOUT_DIR = _HERE.parents[1] / "alembic"


def script_dir() -> Path:
    """The folder of ``env.py`` and ``versions/``: the installed copy, else the checkout's."""
    for candidate in (INSTALLED_DIR, CHECKOUT_DIR):
        if (candidate / "env.py").is_file():
            return candidate
    msg = (
        f"Alembic migration scripts not found: neither {INSTALLED_DIR} (a wheel install) nor "
        f"{CHECKOUT_DIR} (a source checkout) holds env.py; reinstall Sidewalk"
    )
    raise RuntimeError(msg)


def alembic_config(url: str | None = None) -> Config:
    """An Alembic config pointing at the migration scripts and the database in force."""
    cfg = Config()
    cfg.set_main_option("script_location", str(script_dir()))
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
