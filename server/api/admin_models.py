"""Request and response models of the admin resources: jobs, dataset import, tokens."""

from __future__ import annotations

from datetime import datetime
from typing import Any

from pydantic import ConfigDict
from sqlmodel import Field, SQLModel

_JOB_EXAMPLE: dict[str, Any] = {
    "id": 7,
    "kind": "evaluate",
    "status": "running",
    "params": {
        "dataset": "demo-campus",
        "planners": [{"name": "move_base", "params": {"costmap.inflation_radius": 0.55}}],
    },
    "n_total": 2170,
    "n_done": 640,
    "fraction": 0.295,
    "rate_per_s": 42.5,
    "eta_s": 36.0,
    "attempts": 1,
    "cancel_requested": False,
    "error": None,
    "result": {
        "planner_configs": [
            {"planner": "move_base", "planner_config_id": 3, "config_hash": "9c1f2e7a5b3d"}
        ]
    },
    "created_by": "lab-admin",
    "created_at": "2026-12-15T09:30:00Z",
    "started_at": "2026-12-15T09:30:01Z",
    "finished_at": None,
    "heartbeat_at": "2026-12-15T09:30:16Z",
    "synthetic": True,
}


class JobPlanner(SQLModel):
    name: str = Field(min_length=1, schema_extra={"examples": ["move_base"]})
    params: dict[str, Any] = Field(
        default_factory=dict,
        description="parameter overrides, dotted or nested (see GET /planners)",
        schema_extra={"examples": [{"costmap.inflation_radius": 0.55}]},
    )


class EvaluateJobCreate(SQLModel):
    """A batch evaluation: every scenario of ``dataset`` × each planner configuration."""

    model_config = ConfigDict(
        extra="forbid",
        json_schema_extra={
            "examples": [
                {
                    "dataset": "demo-campus",
                    "planners": [
                        {"name": "move_base", "params": {}},
                        {"name": "move_base", "params": {"costmap.inflation_radius": 0.3}},
                        {"name": "cohan", "params": {}},
                    ],
                }
            ]
        },
    )

    dataset: str = Field(min_length=1, max_length=200)
    planners: list[JobPlanner] = Field(min_length=1, max_length=50)


class JobPublic(SQLModel):
    """A job and its progress; ``n_*`` count scenarios × planner configs (bags for ingest)."""

    model_config = ConfigDict(json_schema_extra={"examples": [_JOB_EXAMPLE]})

    id: int
    kind: str = Field(description="evaluate | ingest")
    status: str = Field(description="queued | running | cancelling | cancelled | done | failed")
    params: dict[str, Any]
    n_total: int
    n_done: int
    fraction: float = Field(description="n_done / n_total")
    rate_per_s: float | None = Field(description="units per second in the current attempt")
    eta_s: float | None = Field(description="seconds left at the current rate")
    attempts: int = Field(description="times a runner started it (a resumed job counts again)")
    cancel_requested: bool
    error: str | None
    result: dict[str, Any] | None = Field(
        description="evaluate: planner configs and outcomes; ingest: one entry per bag"
    )
    created_by: str | None = Field(description="name of the token that created it")
    created_at: datetime
    started_at: datetime | None
    finished_at: datetime | None
    heartbeat_at: datetime | None
    synthetic: bool = Field(description="true when the dataset holds SYNTHETIC bags")


class JobsPublic(SQLModel):
    model_config = ConfigDict(
        json_schema_extra={"examples": [{"data": [_JOB_EXAMPLE], "count": 1}]}
    )

    data: list[JobPublic]
    count: int = Field(description="total matching jobs (before limit/offset)")


class ImportCreate(SQLModel):
    """Ingest bags from a path inside a configured data root (``SIDEWALK_DATA_ROOTS``)."""

    model_config = ConfigDict(
        extra="forbid",
        json_schema_extra={"examples": [{"path": "scand/2026-12-01", "dataset": "scand-december"}]},
    )

    path: str = Field(
        min_length=1,
        max_length=4096,
        description="a .bag file or a folder (searched recursively); relative to a data root, "
        "or absolute inside one",
    )
    dataset: str = Field(min_length=1, max_length=200, description="dataset to ingest into")


class DataRootsPublic(SQLModel):
    model_config = ConfigDict(
        json_schema_extra={"examples": [{"roots": ["/srv/sidewalk/data", "/srv/scand"]}]}
    )

    roots: list[str]


class TokenCreate(SQLModel):
    model_config = ConfigDict(
        extra="forbid",
        json_schema_extra={"examples": [{"name": "tablet-1", "role": "experimenter"}]},
    )

    name: str = Field(min_length=1, max_length=200, description="unique; who or what uses it")
    role: str = Field(description="viewer | experimenter | admin")


class TokenPublic(SQLModel):
    model_config = ConfigDict(
        json_schema_extra={
            "examples": [
                {
                    "id": 2,
                    "name": "tablet-1",
                    "role": "experimenter",
                    "created_at": "2026-12-15T09:00:00Z",
                    "last_used_at": None,
                    "revoked": False,
                }
            ]
        }
    )

    id: int
    name: str
    role: str
    created_at: datetime
    last_used_at: datetime | None
    revoked: bool


class TokenCreated(TokenPublic):
    """The new token; ``token`` is shown this once and never stored."""

    model_config = ConfigDict(
        json_schema_extra={
            "examples": [
                {
                    "id": 2,
                    "name": "tablet-1",
                    "role": "experimenter",
                    "created_at": "2026-12-15T09:00:00Z",
                    "last_used_at": None,
                    "revoked": False,
                    "token": "q3YdX0c1m5sVv8Jm1pQz7n2o0XbA4k9wR6tLhC3eF5g",
                }
            ]
        }
    )

    token: str


class TokensPublic(SQLModel):
    model_config = ConfigDict(
        json_schema_extra={
            "examples": [
                {
                    "data": [
                        {
                            "id": 1,
                            "name": "lab-admin",
                            "role": "admin",
                            "created_at": "2026-12-15T08:00:00Z",
                            "last_used_at": "2026-12-15T09:31:00Z",
                            "revoked": False,
                        }
                    ],
                    "count": 1,
                }
            ]
        }
    )

    data: list[TokenPublic]
    count: int
