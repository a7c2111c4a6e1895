"""The one settings object: everything Sidewalk reads from the environment is here."""

from __future__ import annotations

from functools import lru_cache
from pathlib import Path

from pydantic import field_validator
from pydantic_settings import BaseSettings, SettingsConfigDict


class Settings(BaseSettings):
    """Environment-driven settings (prefix ``SIDEWALK_``).

    ``SIDEWALK_HOME`` is the data directory: SQLite database, per-bag arrays, generated bags.
    ``SIDEWALK_DATABASE_URL`` defaults to SQLite inside ``SIDEWALK_HOME``.
    """

    model_config = SettingsConfigDict(env_prefix="SIDEWALK_", env_ignore_empty=True, extra="ignore")

    home: Path = Path(".sidewalk")
    database_url: str | None = None

    @field_validator("home", mode="after")
    @classmethod
    def _absolute_home(cls, value: Path) -> Path:
        # Relative to the working directory at start-up, so later chdirs do not move the data.
        return value.expanduser().resolve()

    @field_validator("database_url", mode="before")
    @classmethod
    def _normalise_postgres(cls, value: str | None) -> str | None:
        if isinstance(value, str) and value.startswith("postgres://"):
            return "postgresql+psycopg://" + value.removeprefix("postgres://")
        return value

    @property
    def db_url(self) -> str:
        """The SQLAlchemy URL in force."""
        return self.database_url or f"sqlite:///{self.home / 'sidewalk.db'}"

    @property
    def arrays_dir(self) -> Path:
        """Where per-bag arrays live (one folder per ingested bag)."""
        return self.home / "arrays"

    @property
    def demo_dir(self) -> Path:
        """Where ``sidewalk demo`` writes the synthetic campus bags."""
        return self.home / "demo"


@lru_cache(maxsize=1)
def get_settings() -> Settings:
    """The process-wide settings, read once."""
    return Settings()
