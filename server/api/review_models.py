"""Response models of the review dashboard's endpoints (``/review``, ``/session``).

Examples sit on the fields, as in ``server.api.models`` (FastAPI drops ``null`` members of
whole-model examples, fastapi/fastapi#5559), taken from the SYNTHETIC demo campus.
"""

from __future__ import annotations

from typing import Literal

from sqlmodel import Field, SQLModel

from server.api.models import BAG_FILE
from server.usecases.review_queue import Outcome, Sort
from server.usecases.tokens import Role


def _ex(*values: object) -> dict[str, list[object]]:
    return {"examples": list(values)}


class QueueItemPublic(SQLModel):
    id: int = Field(schema_extra=_ex(812))
    bag_id: int = Field(schema_extra=_ex(3))
    bag: str = Field(description="the bag's file name", schema_extra=_ex(BAG_FILE))
    dataset: str = Field(schema_extra=_ex("demo-campus"))
    robot: str = Field(schema_extra=_ex("jackal"))
    t: float = Field(
        description="seconds since the bag's first odometry message", schema_extra=_ex(22.5)
    )
    labels: list[str] = Field(
        description="SCAND tags and situations covering t", schema_extra=_ex(["Sidewalk"])
    )
    synthetic: bool = Field(schema_extra=_ex(True))
    hausdorff: float | None = Field(
        description="metres, of the queue's planner configuration; null for a failed plan "
        "(Hausdorff inf) or without a planner",
        schema_extra=_ex(4.12),
    )
    status: str | None = Field(
        description="the plan's status (ok, partial, failed); null without a planner",
        schema_extra=_ex("ok"),
    )
    compliant: bool | None = Field(
        description="Hausdorff <= ε; null without a planner", schema_extra=_ex(False)
    )
    vs_hausdorff: float | None = Field(
        description="metres, of vs_planner's newest configuration; null without one",
        schema_extra=_ex(0.61),
    )
    n_annotations: int = Field(
        description="annotations on the scenario or on a bag range covering its t",
        schema_extra=_ex(1),
    )
    annotation_tags: list[str] = Field(
        description="every tag of those annotations", schema_extra=_ex(["cuts_corner"])
    )


class _QueueContext(SQLModel):
    planner: str | None = Field(
        description="whose scores filter and sort", schema_extra=_ex("move_base")
    )
    planner_config_id: int | None = Field(schema_extra=_ex(2))
    vs_planner: str | None = Field(schema_extra=_ex("hybrid"))
    vs_planner_config_id: int | None = Field(schema_extra=_ex(9))
    eps: float = Field(description="ε, metres: compliant is Hausdorff <= ε", schema_extra=_ex(1.0))
    deviation: float = Field(
        description="metres: a significant deviation is Hausdorff > this", schema_extra=_ex(3.0)
    )


class ReviewQueuePublic(_QueueContext):
    data: list[QueueItemPublic]
    count: int = Field(description="total before limit/offset", schema_extra=_ex(231))
    sort: Sort = Field(schema_extra=_ex("worst"))


class TallyRowPublic(SQLModel):
    tag: str = Field(
        description="an annotation tag, or '(not annotated)'", schema_extra=_ex("cuts_corner")
    )
    n: int = Field(description="sampled scenarios carrying it", schema_extra=_ex(12))
    pct: float = Field(description="% of the sample", schema_extra=_ex(24.0))


class ReviewSamplePublic(_QueueContext):
    data: list[QueueItemPublic] = Field(description="the sample, in the order drawn")
    n: int = Field(
        description="sample size (n, or fewer when the queue is shorter)", schema_extra=_ex(50)
    )
    population: int = Field(description="scenarios in the queue drawn from", schema_extra=_ex(231))
    seed: int = Field(schema_extra=_ex(1))
    n_annotated: int = Field(schema_extra=_ex(37))
    tally: list[TallyRowPublic] = Field(description="most frequent first")
    synthetic: bool = Field(
        description="the sample holds generated (SYNTHETIC) data", schema_extra=_ex(True)
    )


class SessionPublic(SQLModel):
    authenticated: bool = Field(
        description="a valid bearer token or session came with the request",
        schema_extra=_ex(True),
    )
    name: str | None = Field(description="the token's name", schema_extra=_ex("lab-admin"))
    role: Role | None = Field(description="the token's role", schema_extra=_ex("admin"))
    reads_open: bool = Field(
        description="reads need no token (the server binds loopback only)",
        schema_extra=_ex(True),
    )
    can_annotate: bool = Field(description="experimenter or admin", schema_extra=_ex(True))
    can_plan: bool = Field(description="experimenter or admin", schema_extra=_ex(True))
    can_run_jobs: bool = Field(description="admin", schema_extra=_ex(True))
    auth: Literal["bearer", "cookie", "none"] = Field(
        description="how the request was authenticated: an Authorization header, the session "
        "cookie of POST /session, or neither",
        schema_extra=_ex("bearer"),
    )


__all__ = [
    "Outcome",
    "QueueItemPublic",
    "ReviewQueuePublic",
    "ReviewSamplePublic",
    "SessionPublic",
    "TallyRowPublic",
]
