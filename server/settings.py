"""The one settings object: everything Sidewalk reads from the environment is here."""

from __future__ import annotations

from functools import lru_cache
from pathlib import Path
from typing import Annotated

from pydantic import Field, ValidationError, field_validator
from pydantic_settings import BaseSettings, NoDecode, SettingsConfigDict

# The paper's thresholds (Raj, Hu et al.) on the Hausdorff distance to the demonstration: within
# PAPER_EPS_M a path is socially compliant, beyond PAPER_DEVIATION_M a significant deviation.
# Library defaults; what a command or request uses is Settings.eps_m / deviation_m.
PAPER_EPS_M = 1.0  # m
PAPER_DEVIATION_M = 3.0  # m

# Failure reasons a reviewer may tag an annotation with (social navigation). With "other" in
# the vocabulary, tags outside it are accepted too.
DEFAULT_ANNOTATION_TAGS: tuple[str, ...] = (
    "cuts_corner",
    "too_close_to_person",
    "ignores_queue",
    "wrong_side",
    "hesitates",
    "freezes",
    "collision_risk",
    "detour_too_wide",
    "perception_miss",
    "other",
)


class Settings(BaseSettings):
    """Environment-driven settings (prefix ``SIDEWALK_``).

    ``SIDEWALK_HOME`` is the data directory: SQLite database, per-bag arrays, generated bags.
    ``SIDEWALK_DATABASE_URL`` defaults to SQLite inside ``SIDEWALK_HOME``.
    """

    model_config = SettingsConfigDict(env_prefix="SIDEWALK_", env_ignore_empty=True, extra="ignore")

    home: Path = Path(".sidewalk")
    database_url: str | None = None
    # Compliance threshold ε and significant-deviation threshold (SIDEWALK_EPS_M,
    # SIDEWALK_DEVIATION_M); `--eps` / `--deviation` override them per command.
    eps_m: float = Field(default=PAPER_EPS_M, gt=0)  # m
    deviation_m: float = Field(default=PAPER_DEVIATION_M, gt=0)  # m
    # The REST API (`sidewalk serve`); reads are open only while it binds a loopback address.
    api_host: str = "127.0.0.1"
    api_port: int = Field(default=8000, ge=1, le=65535)
    api_cors_origins: Annotated[list[str], NoDecode] = Field(default_factory=list)  # CORS closed
    api_max_body_bytes: int = Field(default=1024 * 1024, ge=0)  # bytes per request body
    # Requests the API handles at once; the rest wait. Keep it below the database pool size
    # (15 connections per process), or bursts stall on the pool (see server/api/main.py).
    api_max_in_flight: int = Field(default=12, ge=1)
    # Annotation vocabulary (`SIDEWALK_ANNOTATION_TAGS`, comma-separated or a JSON array).
    annotation_tags: Annotated[list[str], NoDecode] = Field(
        default_factory=lambda: list(DEFAULT_ANNOTATION_TAGS)
    )

    # Where `POST /datasets/import` may read bags from (comma-separated or a JSON array of
    # folders); unset: SIDEWALK_HOME/data and SIDEWALK_HOME/demo. Nothing outside them, ever.
    data_roots: Annotated[list[Path], NoDecode] = Field(default_factory=list)
    # Batch jobs of the API (`POST /jobs`).
    jobs_max_concurrent: int = Field(default=1, ge=1)  # jobs running at once; the rest queue
    jobs_max_queued: int = Field(default=100, ge=1)  # more waiting jobs than this: 429
    jobs_workers: int = Field(default=0, ge=0)  # processes per job; 0: one per CPU core
    jobs_scheduler: str | None = None  # a Dask scheduler (tcp://host:8786) instead of a pool
    jobs_stale_s: float = Field(default=15.0, gt=0)  # heartbeat older than this: job orphaned
    # Dashboard sign-in (`POST /api/v1/session`): how long a cookie session lasts, and origins
    # besides the server's own whose writes it accepts (a reverse proxy's public https origin).
    api_session_ttl_h: float = Field(default=12.0, gt=0)  # h
    api_trusted_origins: Annotated[list[str], NoDecode] = Field(default_factory=list)
    # "Plan now" (`POST /api/v1/planners/{name}/plan`): worker threads, plans waiting for one
    # (more: 429), seconds before the request answers 504, results kept (LRU, in memory).
    plan_workers: int = Field(default=2, ge=1)
    plan_max_queued: int = Field(default=8, ge=0)
    plan_timeout_s: float = Field(default=30.0, gt=0)  # s
    plan_cache_size: int = Field(default=256, ge=0)  # plans; 0: no cache

    @field_validator(
        "api_cors_origins", "api_trusted_origins", "annotation_tags", "data_roots", mode="before"
    )
    @classmethod
    def _split_list(cls, value: object) -> object:
        # A comma-separated list or a JSON array.
        if isinstance(value, str):
            text = value.strip()
            if text.startswith("["):
                import json

                return json.loads(text)
            return [o.strip() for o in text.split(",") if o.strip()]
        return value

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
    def import_roots(self) -> list[Path]:
        """The data roots in force, resolved (symlinks followed)."""
        roots = self.data_roots or [self.home / "data", self.home / "demo"]
        return [Path(r).expanduser().resolve() for r in roots]

    @property
    def job_workers(self) -> int:
        """Processes per job (``SIDEWALK_JOBS_WORKERS``, 0 meaning one per core)."""
        import os

        return self.jobs_workers or os.cpu_count() or 1

    @property
    def demo_dir(self) -> Path:
        """Where ``sidewalk demo`` writes the synthetic campus bags."""
        return self.home / "demo"


class SettingsError(ValueError):
    """A ``SIDEWALK_*`` environment variable Sidewalk cannot use (the message names it)."""


@lru_cache(maxsize=1)
def get_settings() -> Settings:
    """The process-wide settings, read once; ``SettingsError`` names a bad variable."""
    try:
        return Settings()
    except ValidationError as exc:
        first = exc.errors()[0]
        var = "SIDEWALK_" + "_".join(str(p) for p in first["loc"][:1]).upper()
        msg = f"{var}={first.get('input')!r}: {first['msg']}; fix or unset it"
        raise SettingsError(msg) from exc
