"""REST API settings (prefix ``SIDEWALK_API_``); the data settings stay in ``server.settings``."""

from __future__ import annotations

import ipaddress
from typing import Annotated

from pydantic import AliasChoices, Field, field_validator
from pydantic_settings import BaseSettings, NoDecode, SettingsConfigDict

LOOPBACK_NAMES = frozenset({"localhost", "127.0.0.1", "::1"})


class ApiSettings(BaseSettings):
    """Where ``sidewalk serve`` listens and what it lets in.

    ``SIDEWALK_API_CORS_ORIGINS`` (or ``SIDEWALK_CORS_ORIGINS``) is a comma-separated list or a
    JSON array; CORS is closed (no middleware) while it is empty.
    """

    model_config = SettingsConfigDict(
        env_prefix="SIDEWALK_API_", env_ignore_empty=True, extra="ignore"
    )

    host: str = "127.0.0.1"
    port: int = Field(default=8000, ge=1, le=65535)
    cors_origins: Annotated[list[str], NoDecode] = Field(
        default_factory=list,
        validation_alias=AliasChoices(
            "cors_origins", "SIDEWALK_API_CORS_ORIGINS", "SIDEWALK_CORS_ORIGINS"
        ),
    )
    max_body_bytes: int = Field(default=1024 * 1024, ge=0)

    @field_validator("cors_origins", mode="before")
    @classmethod
    def _split_origins(cls, value: object) -> object:
        if isinstance(value, str):
            text = value.strip()
            if text.startswith("["):
                import json

                return json.loads(text)
            return [o.strip() for o in text.split(",") if o.strip()]
        return value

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
