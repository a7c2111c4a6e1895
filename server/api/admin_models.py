"""Request and response models of the admin resources: jobs, dataset import, tokens."""

from __future__ import annotations

from datetime import datetime
from typing import Annotated, Any

from pydantic import StringConstraints
from sqlmodel import Field, SQLModel

from server.api.models import NO_NUL
from server.db.models import JobKind, JobStatus
from server.usecases.tokens import Role

Text = Annotated[str, StringConstraints(pattern=NO_NUL, min_length=1, max_length=200)]

_JOB_EXAMPLE: dict[str, Any] = {
    "id": 7,
    "kind": "evaluate",
    "status": "running",
    "params": {
        "dataset": "demo-campus",
        "planners": [{"name": "move_base", "params": {"inflation_radius_jackal_m": 0.3}}],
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
    name: Text = Field(schema_extra={"examples": ["move_base"]})
    params: dict[str, Any] = Field(
        default_factory=dict,
        description="parameter overrides, dotted or nested (see GET /planners)",
        schema_extra={"examples": [{"inflation_radius_jackal_m": 0.3}]},
    )


class EvaluateJobCreate(SQLModel):
    """A batch evaluation: every scenario of ``dataset`` × each planner configuration."""

    model_config = {
        "extra": "forbid",
        "json_schema_extra": {
            "examples": [
                {
                    "dataset": "demo-campus",
                    "planners": [
                        {"name": "move_base", "params": {}},
                        {"name": "move_base", "params": {"inflation_radius_jackal_m": 0.3}},
                        {"name": "cohan", "params": {}},
                    ],
                }
            ]
        },
    }

    dataset: Text
    planners: list[JobPlanner] = Field(min_length=1, max_length=50)


def _ex(name: str) -> dict[str, Any]:
    # Examples sit on the fields: FastAPI drops null members of a model-level example, which
    # would leave required nullable fields missing from it.
    return {"examples": [_JOB_EXAMPLE[name]]} if _JOB_EXAMPLE[name] is not None else {}


class JobPublic(SQLModel):
    """A job and its progress; ``n_*`` count scenarios × planner configs (bags for ingest)."""

    id: int = Field(schema_extra=_ex("id"))
    kind: JobKind = Field(schema_extra=_ex("kind"))
    status: JobStatus = Field(schema_extra=_ex("status"))
    params: dict[str, Any] = Field(schema_extra=_ex("params"))
    n_total: int = Field(schema_extra=_ex("n_total"))
    n_done: int = Field(schema_extra=_ex("n_done"))
    fraction: float = Field(description="n_done / n_total", schema_extra=_ex("fraction"))
    rate_per_s: float | None = Field(
        description="units per second in the current attempt", schema_extra=_ex("rate_per_s")
    )
    eta_s: float | None = Field(
        description="seconds left at the current rate", schema_extra=_ex("eta_s")
    )
    attempts: int = Field(
        description="times a runner started it (a resumed job counts again)",
        schema_extra=_ex("attempts"),
    )
    cancel_requested: bool = Field(schema_extra=_ex("cancel_requested"))
    error: str | None = Field(schema_extra={"examples": ["1 of 3 bags failed to ingest"]})
    result: dict[str, Any] | None = Field(
        description="evaluate: planner configs and outcomes; ingest: one entry per bag",
        schema_extra=_ex("result"),
    )
    created_by: str | None = Field(
        description="name of the token that created it", schema_extra=_ex("created_by")
    )
    created_at: datetime = Field(schema_extra=_ex("created_at"))
    started_at: datetime | None = Field(schema_extra=_ex("started_at"))
    finished_at: datetime | None = Field(schema_extra={"examples": ["2026-12-15T09:31:02Z"]})
    heartbeat_at: datetime | None = Field(schema_extra=_ex("heartbeat_at"))
    synthetic: bool = Field(
        description="true when the dataset holds SYNTHETIC bags", schema_extra=_ex("synthetic")
    )


class JobsPublic(SQLModel):
    data: list[JobPublic]
    count: int = Field(
        description="total matching jobs (before limit/offset)", schema_extra={"examples": [1]}
    )


class ImportCreate(SQLModel):
    """Ingest bags from a path inside a configured data root (``SIDEWALK_DATA_ROOTS``)."""

    model_config = {
        "extra": "forbid",
        "json_schema_extra": {
            "examples": [{"path": "scand/2026-12-01", "dataset": "scand-december"}]
        },
    }

    path: Annotated[str, StringConstraints(pattern=NO_NUL, min_length=1, max_length=4096)] = Field(
        description="a .bag file or a folder (searched recursively); relative to a data root, "
        "or absolute inside one",
    )
    dataset: Text = Field(description="dataset to ingest into")


class DataRootsPublic(SQLModel):
    model_config = {
        "json_schema_extra": {"examples": [{"roots": ["/srv/sidewalk/data", "/srv/scand"]}]}
    }

    roots: list[str]


class TokenCreate(SQLModel):
    model_config = {
        "extra": "forbid",
        "json_schema_extra": {"examples": [{"name": "tablet-1", "role": "experimenter"}]},
    }

    name: Text = Field(description="unique; who or what uses it")
    role: Role


class TokenPublic(SQLModel):
    # Examples on the fields (see _ex): last_used_at is null until the first use.
    id: int = Field(schema_extra={"examples": [2]})
    name: str = Field(schema_extra={"examples": ["tablet-1"]})
    role: Role = Field(schema_extra={"examples": ["experimenter"]})
    created_at: datetime = Field(schema_extra={"examples": ["2026-12-15T09:00:00Z"]})
    last_used_at: datetime | None = Field(schema_extra={"examples": ["2026-12-15T09:31:00Z"]})
    revoked: bool = Field(schema_extra={"examples": [False]})


class TokenCreated(TokenPublic):
    """The new token; ``token`` is shown this once and never stored."""

    token: str = Field(schema_extra={"examples": ["q3YdX0c1m5sVv8Jm1pQz7n2o0XbA4k9wR6tLhC3eF5g"]})


class TokensPublic(SQLModel):
    data: list[TokenPublic]
    count: int = Field(schema_extra={"examples": [1]})
