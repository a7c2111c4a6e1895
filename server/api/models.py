"""Response and request models of the REST API (SQLModel, not tables)."""

from __future__ import annotations

from datetime import datetime
from typing import Any

from sqlmodel import Field, SQLModel


class HealthPublic(SQLModel):
    status: str = Field(schema_extra={"examples": ["ok"]})
    database: str = Field(schema_extra={"examples": ["ok"]})
    revision: str | None = Field(default=None, schema_extra={"examples": ["0004"]})


# Datasets
class DatasetPublic(SQLModel):
    id: int
    name: str = Field(schema_extra={"examples": ["demo-campus"]})
    n_bags: int
    n_scenarios: int
    synthetic: bool = Field(description="true when any bag of the dataset is SYNTHETIC")
    created_at: datetime


class DatasetsPublic(SQLModel):
    data: list[DatasetPublic]
    count: int


# Bags
class SituationPublic(SQLModel):
    label: str = Field(schema_extra={"examples": ["narrow_doorway"]})
    t_start_s: float
    t_end_s: float


class BagPublic(SQLModel):
    id: int
    dataset_id: int
    dataset: str
    file_name: str = Field(schema_extra={"examples": ["A_Jackal_SimCampus_Sidewalk_1.bag"]})
    robot: str = Field(schema_extra={"examples": ["jackal"]})
    has_lidar: bool
    synthetic: bool
    duration_s: float
    tags: list[str]
    warnings: list[str]
    n_scenarios: int
    situations: list[SituationPublic]


class BagsPublic(SQLModel):
    data: list[BagPublic]
    count: int


# Scenarios
class ScenarioPublic(SQLModel):
    id: int
    bag_id: int
    bag: str
    dataset: str
    robot: str
    t: float = Field(description="seconds since the bag's first odometry message")
    pose_odom: list[float] = Field(schema_extra={"examples": [[1.0, 2.0, 0.1]]})
    goal_odom: list[float]
    goal_robot: list[float] = Field(schema_extra={"examples": [[10.0, 0.2]]})
    has_lidar: bool
    labels: list[str]
    synthetic: bool
    hausdorff: float | None = Field(
        default=None, description="the filtered planner's score (only with ?planner=)"
    )


class ScenariosPublic(SQLModel):
    data: list[ScenarioPublic]
    count: int = Field(description="total matching scenarios (before limit/offset)")


class ScorePublic(SQLModel):
    planner: str = Field(schema_extra={"examples": ["move_base"]})
    planner_config_id: int
    config_hash: str
    hausdorff: float | None = Field(description="metres; null for a failed plan (infinite)")
    frechet: float | None
    ade: float | None
    fde: float | None
    compliant: bool
    duration_s: float


class ScenarioDetailPublic(ScenarioPublic):
    demo_robot: list[list[float]] = Field(
        schema_extra={"examples": [[[0.0, 0.0], [0.5, 0.0], [10.0, 0.2]]]}
    )
    scores: list[ScorePublic]


# Planners
class ParameterPublic(SQLModel):
    name: str = Field(schema_extra={"examples": ["costmap.resolution_m"]})
    type: str = Field(schema_extra={"examples": ["float"]})
    default: Any = Field(schema_extra={"examples": [0.05]})


class PlannerPublic(SQLModel):
    name: str = Field(schema_extra={"examples": ["move_base"]})
    doc: str
    parameters: list[ParameterPublic]


class PlannersPublic(SQLModel):
    data: list[PlannerPublic]
    count: int


class PlanRequest(SQLModel):
    scenario_id: int = Field(schema_extra={"examples": [42]})
    parameters: dict[str, Any] = Field(
        default_factory=dict, schema_extra={"examples": [{"costmap.resolution_m": 0.1}]}
    )


class PlanPublic(SQLModel):
    scenario_id: int
    planner: str
    config_hash: str
    path_robot: list[list[float]] = Field(schema_extra={"examples": [[[0.0, 0.0], [10.0, 0.2]]]})
    hausdorff: float | None = Field(description="metres; null when the planner found no path")
    duration_s: float
    compliant: bool
    failed: bool
    synthetic: bool


# Results
class CdfSeriesPublic(SQLModel):
    label: str = Field(schema_extra={"examples": ["move_base"]})
    planner: str
    planner_config_id: int
    n: int
    pct: list[float | None] = Field(description="% of scenarios with Hausdorff <= threshold")


class CdfPublic(SQLModel):
    dataset: str
    synthetic: bool
    thresholds: list[float]
    series: list[CdfSeriesPublic]


class SummaryPublic(SQLModel):
    n: int
    pct_compliant: float | None = Field(description="% with Hausdorff <= eps")
    pct_deviation: float | None = Field(description="% with Hausdorff > deviation")
    median: float | None
    p90: float | None
    eps: float = 1.0
    deviation: float = 3.0


class PlannerCompliancePublic(SQLModel):
    label: str
    planner: str
    planner_config_id: int
    synthetic: bool
    total: SummaryPublic
    per_tag: dict[str, SummaryPublic]
    per_situation: dict[str, SummaryPublic]


class CompliancePublic(SQLModel):
    dataset: str
    synthetic: bool
    data: list[PlannerCompliancePublic]


# Annotations
class AnnotationCreate(SQLModel):
    """Exactly one target: a scenario, or a bag with a time range (``t_start`` ≤ ``t_end``)."""

    model_config = {"extra": "forbid"}  # type: ignore[assignment]

    scenario_id: int | None = Field(default=None, schema_extra={"examples": [42]})
    bag_id: int | None = Field(default=None, schema_extra={"examples": [None]})
    t_start: float | None = Field(
        default=None, ge=0, description="seconds since the bag's first odometry stamp"
    )
    t_end: float | None = Field(default=None, ge=0, description="seconds; >= t_start")
    tags: list[str] = Field(
        default_factory=list,
        description="failure reasons from the configured vocabulary (GET /annotations/tags)",
        schema_extra={"examples": [["cuts_corner", "too_close_to_person"]]},
    )
    note: str = Field(
        default="", max_length=10_000, schema_extra={"examples": ["passes a pedestrian at 0.3 m"]}
    )


class AnnotationUpdate(SQLModel):
    """Fields left out stay as they are."""

    model_config = {"extra": "forbid"}  # type: ignore[assignment]

    tags: list[str] | None = Field(default=None, schema_extra={"examples": [["hesitates"]]})
    note: str | None = Field(
        default=None, max_length=10_000, schema_extra={"examples": ["stops twice at the door"]}
    )


class AnnotationPublic(SQLModel):
    id: int
    scenario_id: int | None = Field(schema_extra={"examples": [42]})
    bag_id: int | None = Field(schema_extra={"examples": [None]})
    t_start: float | None = Field(description="seconds; set for a bag range")
    t_end: float | None = Field(description="seconds; set for a bag range")
    tags: list[str] = Field(schema_extra={"examples": [["cuts_corner"]]})
    note: str = Field(schema_extra={"examples": ["clips the corner by the bike rack"]})
    author: str = Field(
        description="name of the token that wrote it", schema_extra={"examples": ["alice"]}
    )
    created_at: datetime
    updated_at: datetime


class AnnotationsPublic(SQLModel):
    data: list[AnnotationPublic]
    count: int


class AnnotationTagsPublic(SQLModel):
    tags: list[str] = Field(schema_extra={"examples": [["cuts_corner", "freezes", "other"]]})
    open: bool = Field(description="true when the vocabulary has 'other': any tag is accepted")
