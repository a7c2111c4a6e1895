from __future__ import annotations

from typing import Annotated, Any

from fastapi import APIRouter, Query, Response

from server.api import services
from server.api.deps import EngineDep, SessionDep
from server.api.errors import responses
from server.api.models import ScenarioDetailPublic, ScenariosPublic

router = APIRouter(prefix="/scenarios", tags=["scenarios"])


def _csv(value: str | None) -> list[str]:
    return [v.strip() for v in (value or "").split(",") if v.strip()]


@router.get("", response_model=ScenariosPublic, responses=responses(404, 422))
def read_scenarios(
    session: SessionDep,
    *,
    dataset: Annotated[str | None, Query(description="dataset name")] = None,
    bag_id: int | None = None,
    label: Annotated[str | None, Query(description="a SCAND tag or a situation")] = None,
    robot: Annotated[str | None, Query(examples=["jackal"])] = None,
    planner: Annotated[
        str | None, Query(description="score filters use this planner's newest config")
    ] = None,
    hausdorff_min: Annotated[float | None, Query(ge=0)] = None,
    hausdorff_max: Annotated[float | None, Query(ge=0)] = None,
    compliant: Annotated[bool | None, Query(description="Hausdorff <= 1 m")] = None,
    limit: Annotated[int, Query(ge=1, le=500)] = 50,
    offset: Annotated[int, Query(ge=0)] = 0,
) -> Any:
    """Scenarios, filtered and paginated; ``count`` is the total before pagination."""
    data, count = services.list_scenarios(
        session,
        dataset=dataset,
        bag_id=bag_id,
        label=label,
        robot=robot,
        planner=planner,
        hausdorff_min=hausdorff_min,
        hausdorff_max=hausdorff_max,
        compliant=compliant,
        limit=limit,
        offset=offset,
    )
    return {"data": data, "count": count}


@router.get("/{id}", response_model=ScenarioDetailPublic, responses=responses(404))
def read_scenario(session: SessionDep, engine: EngineDep, id: int) -> Any:
    """One scenario: goal, the human demonstration (robot frame at t) and every stored score."""
    return services.get_scenario(session, engine, id)


@router.get(
    "/{id}/bev.png",
    response_class=Response,
    responses={
        200: {"content": {"image/png": {}}, "description": "bird's-eye view"},
        **responses(404, 422),
    },
)
def read_scenario_bev(
    engine: EngineDep,
    id: int,
    *,
    planners: Annotated[
        str | None, Query(description="comma-separated planners run now", examples=["move_base"])
    ] = None,
    layers: Annotated[
        str, Query(description="comma-separated: costmap, people, lidar")
    ] = "costmap,people,lidar",
) -> Response:
    """Server-rendered bird's-eye view: demonstration (green), plans, costmap, people, LiDAR."""
    png = services.bev_png(engine, id, _csv(planners), _csv(layers))
    return Response(content=png, media_type="image/png")
