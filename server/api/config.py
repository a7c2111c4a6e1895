"""The REST API's view of the settings: ``server.settings.Settings`` reads the environment
(``SIDEWALK_API_HOST``, ``SIDEWALK_API_PORT``, ``SIDEWALK_API_CORS_ORIGINS``,
``SIDEWALK_API_MAX_BODY_BYTES``, ``SIDEWALK_API_SESSION_TTL_H``,
``SIDEWALK_API_TRUSTED_ORIGINS``, ``SIDEWALK_ANNOTATION_TAGS``, ``SIDEWALK_DATA_ROOTS``,
``SIDEWALK_JOBS_*``, ``SIDEWALK_PLAN_*``); this typed model is what the app is built from, so
tests can pass their own."""

from __future__ import annotations

import ipaddress
from pathlib import Path
from typing import TYPE_CHECKING

from pydantic import BaseModel, Field

from server.settings import DEFAULT_ANNOTATION_TAGS

if TYPE_CHECKING:
    from server.jobs.runner import RunnerConfig

LOOPBACK_NAMES = frozenset({"localhost", "127.0.0.1", "::1"})


class ApiSettings(BaseModel):
    """Where ``sidewalk serve`` listens and what it lets in (CORS closed while
    ``cors_origins`` is empty)."""

    host: str = "127.0.0.1"
    port: int = Field(default=8000, ge=1, le=65535)
    cors_origins: list[str] = Field(default_factory=list)
    max_body_bytes: int = Field(default=1024 * 1024, ge=0)
    # Requests inside the app at once (the rest queue); below the database pool's size.
    max_in_flight: int = Field(default=12, ge=1)
    annotation_tags: list[str] = Field(default_factory=lambda: list(DEFAULT_ANNOTATION_TAGS))
    data_roots: list[Path] = Field(default_factory=list)  # resolved import roots
    run_jobs: bool = True  # start the job runner with the app
    jobs_max_concurrent: int = Field(default=1, ge=1)
    jobs_max_queued: int = Field(default=100, ge=1)
    jobs_workers: int = Field(default=1, ge=1)
    jobs_scheduler: str | None = None
    jobs_stale_s: float = Field(default=15.0, gt=0)
    session_ttl_h: float = Field(default=12.0, gt=0)  # h, a cookie session's lifetime
    # Origins besides the server's own (scheme://host:port of the request) whose writes a
    # cookie session accepts.
    trusted_origins: list[str] = Field(default_factory=list)
    plan_workers: int = Field(default=2, ge=1)  # threads running "plan now"
    plan_max_queued: int = Field(default=8, ge=0)  # plans waiting for a worker; more: 429
    plan_timeout_s: float = Field(default=30.0, gt=0)  # s before a plan request answers 504
    plan_cache_size: int = Field(default=256, ge=0)  # plan results kept (LRU); 0: none

    @classmethod
    def from_settings(cls) -> ApiSettings:
        """The API settings in force (from the one settings object)."""
        from server.settings import get_settings

        s = get_settings()
        return cls(
            host=s.api_host,
            port=s.api_port,
            cors_origins=s.api_cors_origins,
            max_body_bytes=s.api_max_body_bytes,
            max_in_flight=s.api_max_in_flight,
            annotation_tags=s.annotation_tags,
            data_roots=s.import_roots,
            jobs_max_concurrent=s.jobs_max_concurrent,
            jobs_max_queued=s.jobs_max_queued,
            jobs_workers=s.job_workers,
            jobs_scheduler=s.jobs_scheduler,
            jobs_stale_s=s.jobs_stale_s,
            session_ttl_h=s.api_session_ttl_h,
            trusted_origins=s.api_trusted_origins,
            plan_workers=s.plan_workers,
            plan_max_queued=s.plan_max_queued,
            plan_timeout_s=s.plan_timeout_s,
            plan_cache_size=s.plan_cache_size,
        )

    @property
    def loopback_only(self) -> bool:
        """True when the server binds only a loopback address (reads are then open)."""
        host = self.host.strip().strip("[]").lower()
        if host in LOOPBACK_NAMES:
            return True
        try:
            return ipaddress.ip_address(host).is_loopback
        except ValueError:
            return False

    def runner_config(self) -> RunnerConfig:
        """The job runner's configuration (``SIDEWALK_JOBS_*``)."""
        from server.jobs.runner import RunnerConfig

        return RunnerConfig(
            max_concurrent=self.jobs_max_concurrent,
            workers=self.jobs_workers,
            scheduler=self.jobs_scheduler,
            stale_s=self.jobs_stale_s,
            heartbeat_s=min(2.0, self.jobs_stale_s / 3),
        )
