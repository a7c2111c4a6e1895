"""Response and request models of the REST API (SQLModel, not tables), and the shared
path/query parameters.

Every field carries an example (``schema_extra={"examples": [...]}``) taken from the SYNTHETIC
demo campus (``make demo``: dataset ``demo-campus``, planners ``move_base`` …), so the OpenAPI
schema and ``/docs`` show a coherent example of every request and response. Examples sit on
the fields rather than on whole models because FastAPI drops ``null`` members from object
examples when it writes the schema (fastapi/fastapi#5559); a ``null`` field example survives.
Request bodies also carry whole-model examples (they have no required nullable field).
``tests/api/test_openapi.py`` checks that every example validates against its schema.
"""

from __future__ import annotations

from datetime import datetime
from typing import Annotated, Any, Literal

from fastapi import Path, Query
from pydantic import StringConstraints
from sqlmodel import Field, SQLModel

# Ids and offsets are INTEGER columns: 64-bit in SQLite but 32-bit in PostgreSQL, and a value
# past the column's range fails in the driver (a 500). Parameters are bounded to fit both.
MAX_ID = 2**31 - 1

CREATED_AT = "2026-12-14T09:30:12.581538Z"
BAG_FILE = "A_Jackal_SimQuad_SimUnion_Sat_Nov_20_1.bag"
CONFIG_HASH = "e2dc34560d3d457eced14cc614d69e38be723bc52f999903a449c4b6ff186cbb"


def _ex(*values: Any) -> dict[str, Any]:
    """``schema_extra`` with these examples."""
    return {"examples": list(values)}


def id_path(what: str, example: int = 1) -> Any:
    """A positive integer id in the path (``Path(...)`` for ``Annotated``)."""
    return Path(ge=1, le=MAX_ID, description=f"the {what}'s id", examples=[example])


# PostgreSQL text cannot hold NUL: the driver refuses it (a 500), so text inputs reject it (422).
NO_NUL = r"^[^\x00]*$"


def text_query(description: str, example: str) -> Any:
    """An optional text filter in the query string (no NUL)."""
    return Query(pattern=NO_NUL, description=description, examples=[example])


def id_query(description: str, example: int = 1) -> Any:
    """An optional id filter in the query string."""
    return Query(ge=1, le=MAX_ID, description=description, examples=[example])


LIMIT = Query(ge=1, le=500, description="page size", examples=[50])
OFFSET = Query(ge=0, le=MAX_ID, description="items to skip (after sorting)", examples=[0])


class HealthPublic(SQLModel):
    status: Literal["ok", "error"] = Field(schema_extra=_ex("ok"))
    database: str = Field(
        description="'ok', or 'error: <exception>' when it is unreachable", schema_extra=_ex("ok")
    )
    revision: str | None = Field(
        default=None, description="the Alembic revision of the database", schema_extra=_ex("0006")
    )


# Datasets
class DatasetPublic(SQLModel):
    id: int = Field(schema_extra=_ex(1))
    name: str = Field(schema_extra=_ex("demo-campus"))
    n_bags: int = Field(schema_extra=_ex(6))
    n_scenarios: int = Field(schema_extra=_ex(1643))
    synthetic: bool = Field(
        description="true when any bag of the dataset is SYNTHETIC", schema_extra=_ex(True)
    )
    created_at: datetime = Field(schema_extra=_ex(CREATED_AT))


class DatasetsPublic(SQLModel):
    data: list[DatasetPublic]
    count: int = Field(schema_extra=_ex(1))


# Bags
class SituationPublic(SQLModel):
    label: str = Field(schema_extra=_ex("against_traffic"))
    t_start_s: float = Field(
        description="seconds since the bag's first odometry message", schema_extra=_ex(7.54)
    )
    t_end_s: float = Field(schema_extra=_ex(27.04))


class BagPublic(SQLModel):
    id: int = Field(schema_extra=_ex(1))
    dataset_id: int = Field(schema_extra=_ex(1))
    dataset: str = Field(schema_extra=_ex("demo-campus"))
    file_name: str = Field(schema_extra=_ex(BAG_FILE))
    robot: str = Field(schema_extra=_ex("jackal"))
    has_lidar: bool = Field(schema_extra=_ex(True))
    synthetic: bool = Field(schema_extra=_ex(True))
    duration_s: float = Field(schema_extra=_ex(149.98))
    tags: list[str] = Field(
        description="SCAND tags (tags.csv)", schema_extra=_ex(["Against Traffic", "Sidewalk"])
    )
    warnings: list[str] = Field(description="ingest warnings", schema_extra=_ex([]))
    n_scenarios: int = Field(schema_extra=_ex(274))
    situations: list[SituationPublic]


class BagsPublic(SQLModel):
    data: list[BagPublic]
    count: int = Field(schema_extra=_ex(1))


# Scenarios
class ScenarioPublic(SQLModel):
    id: int = Field(schema_extra=_ex(42))
    bag_id: int = Field(schema_extra=_ex(1))
    bag: str = Field(description="the bag's file name", schema_extra=_ex(BAG_FILE))
    dataset: str = Field(schema_extra=_ex("demo-campus"))
    robot: str = Field(schema_extra=_ex("jackal"))
    t: float = Field(
        description="seconds since the bag's first odometry message", schema_extra=_ex(22.5)
    )
    pose_odom: list[float] = Field(
        description="[x, y, yaw] (m, rad) in the odom frame",
        schema_extra=_ex([157.21, 82.35, 0.0119]),
    )
    goal_odom: list[float] = Field(
        description="[x, y] in the odom frame", schema_extra=_ex([167.21, 82.47])
    )
    goal_robot: list[float] = Field(
        description="[x, y] in the robot frame at t", schema_extra=_ex([10.0, 0.0])
    )
    has_lidar: bool = Field(schema_extra=_ex(True))
    labels: list[str] = Field(
        description="SCAND tags and situations",
        schema_extra=_ex(["Against Traffic", "Sidewalk", "against_traffic"]),
    )
    synthetic: bool = Field(schema_extra=_ex(True))
    hausdorff: float | None = Field(
        default=None,
        description="the filtered planner's score in metres (only with ?planner=)",
        schema_extra=_ex(0.385),
    )


class ScenariosPublic(SQLModel):
    data: list[ScenarioPublic]
    count: int = Field(
        description="total matching scenarios (before limit/offset)", schema_extra=_ex(1643)
    )


class ScorePublic(SQLModel):
    planner: str = Field(schema_extra=_ex("move_base"))
    planner_config_id: int = Field(schema_extra=_ex(2))
    config_hash: str = Field(schema_extra=_ex(CONFIG_HASH))
    hausdorff: float | None = Field(
        description="metres; null for a failed plan (infinite)", schema_extra=_ex(0.385)
    )
    frechet: float | None = Field(description="metres (secondary)", schema_extra=_ex(0.412))
    ade: float | None = Field(description="metres (secondary)", schema_extra=_ex(0.121))
    fde: float | None = Field(description="metres (secondary)", schema_extra=_ex(0.0))
    compliant: bool = Field(
        description="Hausdorff <= ε (SIDEWALK_EPS_M, 1 m by default)", schema_extra=_ex(True)
    )
    duration_s: float = Field(description="planner wall time", schema_extra=_ex(0.0093))


class ScenarioDetailPublic(ScenarioPublic):
    demo_robot: list[list[float]] = Field(
        description="the demonstration [[x, y], ...] in the robot frame at t, (0, 0) to the goal",
        schema_extra=_ex([[0.0, 0.0], [5.0, 0.06], [10.0, 0.0]]),
    )
    scores: list[ScorePublic]


# Planners
class ParameterPublic(SQLModel):
    name: str = Field(
        description="dotted for parameter groups (e.g. hateb.fov_deg)",
        schema_extra=_ex("resolution_m"),
    )
    type: str = Field(schema_extra=_ex("float"))
    default: Any = Field(schema_extra=_ex(0.05))


class PlannerPublic(SQLModel):
    name: str = Field(schema_extra=_ex("move_base"))
    doc: str = Field(
        schema_extra=_ex("move_base's navfn global plan on a costmap_2d built from the LiDAR.")
    )
    parameters: list[ParameterPublic]


class PlannersPublic(SQLModel):
    data: list[PlannerPublic]
    count: int = Field(schema_extra=_ex(7))


class PlanRequest(SQLModel):
    model_config = {
        "json_schema_extra": {
            "examples": [
                {"scenario_id": 42, "parameters": {"resolution_m": 0.1}},
                {"scenario_id": 42},
            ]
        }
    }

    scenario_id: int = Field(ge=1, le=MAX_ID, schema_extra=_ex(42))
    parameters: dict[str, Any] = Field(
        default_factory=dict,
        description="the planner's parameters (GET /planners/{name}); dotted or nested groups",
        schema_extra=_ex({"resolution_m": 0.1}),
    )


class CheckpointUsedPublic(SQLModel):
    id: int = Field(schema_extra=_ex(3))
    name: str = Field(schema_extra=_ex("bc-demo-campus-1a2b3c4d"))
    kind: str = Field(schema_extra=_ex("bc"))
    dataset: str = Field(description="the dataset it was trained on", schema_extra=_ex("campus"))
    content_hash: str | None = Field(
        description="SHA-256 of its weights and training config: its identity",
        schema_extra=_ex("9f2c" * 16),
    )
    created_at: str = Field(schema_extra=_ex("2026-12-17T10:00:00+00:00"))
    selected: Literal["parameter", "newest of dataset", "newest"] = Field(
        description="named by the checkpoint parameter, or the newest of its kind",
        schema_extra=_ex("newest of dataset"),
    )
    description: str = Field(
        schema_extra=_ex(
            "bc checkpoint 'bc-demo-campus-1a2b3c4d' (the newest bc checkpoint of dataset 'campus')"
        )
    )


class PlanPublic(SQLModel):
    scenario_id: int = Field(schema_extra=_ex(42))
    planner: str = Field(schema_extra=_ex("move_base"))
    config_hash: str = Field(schema_extra=_ex(CONFIG_HASH))
    path_robot: list[list[float]] = Field(
        description="[[x, y], ...] in the robot frame at t; empty when no path was found",
        schema_extra=_ex([[0.0, 0.0], [5.0, 0.1], [10.0, 0.0]]),
    )
    hausdorff: float | None = Field(
        description="metres; null when the planner found no path", schema_extra=_ex(0.385)
    )
    duration_s: float = Field(schema_extra=_ex(0.0093))
    compliant: bool = Field(schema_extra=_ex(True))
    status: Literal["ok", "partial", "failed"] = Field(
        description="ok: reaches the goal; partial: stops short, scored as planned; "
        "failed: no path, hausdorff null and never compliant",
        schema_extra=_ex("ok"),
    )
    reason: str = Field(
        description="why the plan is partial or failed; empty when ok", schema_extra=_ex("")
    )
    failed: bool = Field(description="status == 'failed'", schema_extra=_ex(False))
    synthetic: bool = Field(schema_extra=_ex(True))
    checkpoint: CheckpointUsedPublic | None = Field(
        default=None,
        description="bc / hybrid: the checkpoint used (without a checkpoint parameter, the "
        "newest of the scenario's dataset, else the newest); null for other planners",
    )


# Results
class CdfSeriesPublic(SQLModel):
    label: str = Field(
        description="the planner, plus its config when several are compared",
        schema_extra=_ex("move_base"),
    )
    planner: str = Field(schema_extra=_ex("move_base"))
    planner_config_id: int = Field(schema_extra=_ex(2))
    n: int = Field(schema_extra=_ex(1643))
    pct: list[float | None] = Field(
        description="% of scenarios with Hausdorff <= each threshold",
        schema_extra=_ex([0.0, 41.2, 73.9]),
    )


class CdfPublic(SQLModel):
    dataset: str = Field(schema_extra=_ex("demo-campus"))
    synthetic: bool = Field(schema_extra=_ex(True))
    thresholds: list[float] = Field(
        description="metres (0 to 10 m by 0.05 m)", schema_extra=_ex([0.0, 0.5, 1.0])
    )
    series: list[CdfSeriesPublic]


_SUMMARY = {
    "n": 1643,
    "pct_compliant": 73.9,
    "pct_deviation": 6.0,
    "median": 0.52,
    "p90": 2.91,
    "eps": 1.0,
    "deviation": 3.0,
}


class SummaryPublic(SQLModel):
    n: int = Field(schema_extra=_ex(1643))
    pct_compliant: float | None = Field(
        description="% with Hausdorff <= eps", schema_extra=_ex(73.9)
    )
    pct_deviation: float | None = Field(
        description="% with Hausdorff > deviation", schema_extra=_ex(6.0)
    )
    median: float | None = Field(description="metres", schema_extra=_ex(0.52))
    p90: float | None = Field(description="metres", schema_extra=_ex(2.91))
    eps: float = Field(description="ε used, metres (SIDEWALK_EPS_M)", schema_extra=_ex(1.0))
    deviation: float = Field(
        description="deviation threshold used, metres (SIDEWALK_DEVIATION_M)", schema_extra=_ex(3.0)
    )


class PlannerCompliancePublic(SQLModel):
    label: str = Field(schema_extra=_ex("move_base"))
    planner: str = Field(schema_extra=_ex("move_base"))
    planner_config_id: int = Field(schema_extra=_ex(2))
    synthetic: bool = Field(schema_extra=_ex(True))
    total: SummaryPublic
    per_tag: dict[str, SummaryPublic] = Field(
        description="per SCAND tag", schema_extra=_ex({"Sidewalk": _SUMMARY})
    )
    per_situation: dict[str, SummaryPublic] = Field(
        description="per situation", schema_extra=_ex({"against_traffic": _SUMMARY})
    )


class CompliancePublic(SQLModel):
    dataset: str = Field(schema_extra=_ex("demo-campus"))
    synthetic: bool = Field(schema_extra=_ex(True))
    data: list[PlannerCompliancePublic]


# Annotations
_TAGS_DESCRIPTION = "failure reasons from the configured vocabulary (GET /annotations/tags)"
_NOTE_MAX = 10_000
# Not empty, not only blanks, no NUL.
Tag = Annotated[str, StringConstraints(pattern=r"^[^\x00]*[^\x00\s][^\x00]*$")]
Note = Annotated[str, StringConstraints(pattern=NO_NUL, max_length=_NOTE_MAX)]


class AnnotationCreate(SQLModel):
    """Exactly one target: a scenario, or a bag with a time range (``t_start`` ≤ ``t_end``)."""

    model_config = {
        "extra": "forbid",
        "json_schema_extra": {
            "examples": [
                {
                    "scenario_id": 42,
                    "tags": ["cuts_corner", "too_close_to_person"],
                    "note": "passes a pedestrian at 0.3 m",
                },
                {"bag_id": 1, "t_start": 38.4, "t_end": 45.0, "tags": ["hesitates"], "note": ""},
            ]
        },
    }

    scenario_id: int | None = Field(default=None, ge=1, le=MAX_ID, schema_extra=_ex(42))
    bag_id: int | None = Field(default=None, ge=1, le=MAX_ID, schema_extra=_ex(1))
    t_start: float | None = Field(
        default=None,
        ge=0,
        description="seconds since the bag's first odometry stamp (with bag_id)",
        schema_extra=_ex(38.4),
    )
    t_end: float | None = Field(
        default=None,
        ge=0,
        description="seconds; t_start <= t_end <= the bag's duration",
        schema_extra=_ex(45.0),
    )
    tags: list[Tag] = Field(
        default_factory=list,
        description=_TAGS_DESCRIPTION,
        schema_extra=_ex(["cuts_corner", "too_close_to_person"]),
    )
    note: Note = Field(default="", schema_extra=_ex("passes a pedestrian at 0.3 m"))


class AnnotationUpdate(SQLModel):
    """Fields left out stay as they are."""

    model_config = {
        "extra": "forbid",
        "json_schema_extra": {
            "examples": [
                {"tags": ["hesitates"], "note": "stops twice at the door"},
                {"note": "on second look: fine"},
            ]
        },
    }

    tags: list[Tag] | None = Field(
        default=None, description=_TAGS_DESCRIPTION, schema_extra=_ex(["hesitates"])
    )
    note: Note | None = Field(default=None, schema_extra=_ex("stops twice at the door"))


class AnnotationPublic(SQLModel):
    id: int = Field(schema_extra=_ex(1))
    scenario_id: int | None = Field(
        description="set for a scenario annotation", schema_extra=_ex(42)
    )
    bag_id: int | None = Field(description="set for a bag range", schema_extra=_ex(None))
    t_start: float | None = Field(
        description="seconds; set for a bag range", schema_extra=_ex(None)
    )
    t_end: float | None = Field(description="seconds; set for a bag range", schema_extra=_ex(None))
    tags: list[str] = Field(schema_extra=_ex(["cuts_corner"]))
    note: str = Field(schema_extra=_ex("clips the corner by the bike rack"))
    author: str = Field(
        description="name of the token that wrote it; only it or an admin may edit or delete",
        schema_extra=_ex("alice"),
    )
    created_at: datetime = Field(schema_extra=_ex("2026-12-14T10:02:41.914145Z"))
    updated_at: datetime = Field(schema_extra=_ex("2026-12-14T10:02:41.914157Z"))


class AnnotationsPublic(SQLModel):
    data: list[AnnotationPublic]
    count: int = Field(description="total before limit/offset", schema_extra=_ex(1))


class AnnotationTagsPublic(SQLModel):
    tags: list[str] = Field(schema_extra=_ex(["cuts_corner", "freezes", "other"]))
    open: bool = Field(
        description="true when the vocabulary has 'other': any tag is accepted",
        schema_extra=_ex(True),
    )
