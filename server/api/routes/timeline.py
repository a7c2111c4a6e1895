"""A bag's timeline (``GET /bags/{id}/timeline``): its scenarios in time order, the robot's
odom pose at each, and every scored planner configuration's Hausdorff, in one call."""

from __future__ import annotations

from dataclasses import asdict
from typing import Annotated, Any

from fastapi import APIRouter
from pydantic import BaseModel, Field

from server.api.deps import SessionDep
from server.api.errors import responses
from server.api.models import BAG_FILE, id_path
from server.usecases.timeline import bag_timeline

router = APIRouter(prefix="/bags", tags=["bags"])


class TimelinePlannerPublic(BaseModel):
    planner: str = Field(examples=["move_base"])
    planner_config_id: int = Field(examples=[2])
    label: str = Field(
        description="planner name, '#<config id>' added when the bag has several of it",
        examples=["move_base"],
    )
    hausdorff_m: list[float | None] = Field(
        description="per scenario (aligned with scenario_ids), metres; null where not "
        "scored or where the plan failed (Hausdorff infinite)",
        examples=[[0.41, 3.72, None]],
    )
    status: list[str | None] = Field(
        description="per scenario: ok, partial or failed; null where not scored",
        examples=[["ok", "partial", "failed"]],
    )


class BagTimelinePublic(BaseModel):
    bag_id: int = Field(examples=[1])
    file_name: str = Field(examples=[BAG_FILE])
    dataset: str = Field(examples=["demo-campus"])
    robot: str = Field(examples=["jackal"])
    synthetic: bool = Field(examples=[True])
    duration_s: float = Field(examples=[149.98])
    eps_m: float = Field(description="compliance threshold ε (m)", examples=[1.0])
    deviation_m: float = Field(description="'deviates' threshold (m)", examples=[3.0])
    scenario_ids: list[int] = Field(description="in time order", examples=[[41, 42, 43]])
    t_s: list[float] = Field(
        description="s since the bag's first odometry stamp", examples=[[22.0, 22.5, 23.0]]
    )
    x_odom_m: list[float] = Field(
        description="robot x at each t, odom frame", examples=[[157.2, 157.7, 158.1]]
    )
    y_odom_m: list[float] = Field(
        description="robot y at each t, odom frame", examples=[[82.3, 82.4, 82.4]]
    )
    yaw_odom_rad: list[float] = Field(
        description="robot yaw at each t, odom frame", examples=[[0.01, 0.02, 0.02]]
    )
    planners: list[TimelinePlannerPublic]


@router.get(
    "/{id}/timeline",
    response_model=BagTimelinePublic,
    summary="A bag's scenarios in time order with every planner's Hausdorff",
    responses=responses(404, 422),
)
def read_bag_timeline(session: SessionDep, id: Annotated[int, id_path("bag")]) -> Any:
    """Every scenario of the bag in time order (id, t, odom pose) and, per scored planner
    configuration, its Hausdorff and status at each (columns aligned with ``scenario_ids``),
    with the ε and deviation thresholds; 404 for an unknown bag."""
    from server.settings import get_settings

    settings = get_settings()
    tl = bag_timeline(session, id, eps_m=settings.eps_m, deviation_m=settings.deviation_m)
    return asdict(tl)
