from __future__ import annotations

from typing import Annotated, Any

from fastapi import APIRouter, Query, Response
from fastapi.responses import JSONResponse

from server.api.deps import EngineDep, SessionDep
from server.api.errors import responses
from server.api.models import (
    LIMIT,
    OFFSET,
    ScenarioDetailPublic,
    ScenariosPublic,
    id_path,
    id_query,
    text_query,
)
from server.usecases import planning, scenarios

router = APIRouter(prefix="/scenarios", tags=["scenarios"])

# A comma-separated subset of planning.BEV_LAYERS, possibly empty (the demonstration only).
_LAYER = "(?:costmap|people|lidar)"
LAYERS_PATTERN = rf"^\s*(?:{_LAYER}\s*(?:,\s*{_LAYER}\s*)*)?$"


def _csv(value: str | None) -> list[str]:
    return [v.strip() for v in (value or "").split(",") if v.strip()]


@router.get(
    "",
    response_model=ScenariosPublic,
    summary="List and filter scenarios",
    responses=responses(404, 422),
)
def read_scenarios(
    session: SessionDep,
    *,
    dataset: Annotated[str | None, text_query("dataset name", "demo-campus")] = None,
    bag_id: Annotated[int | None, id_query("the bag's id")] = None,
    label: Annotated[str | None, text_query("a SCAND tag or a situation", "Sidewalk")] = None,
    robot: Annotated[str | None, text_query("jackal or spot", "jackal")] = None,
    planner: Annotated[
        str | None,
        text_query("score filters use this planner's newest config", "move_base"),
    ] = None,
    hausdorff_min: Annotated[
        float | None, Query(ge=0, description="metres; needs planner=", examples=[1.0])
    ] = None,
    hausdorff_max: Annotated[
        float | None, Query(ge=0, description="metres; needs planner=", examples=[3.0])
    ] = None,
    compliant: Annotated[
        bool | None,
        Query(description="Hausdorff <= ε (SIDEWALK_EPS_M, 1 m); needs planner=", examples=[False]),
    ] = None,
    limit: Annotated[int, LIMIT] = 50,
    offset: Annotated[int, OFFSET] = 0,
) -> Response:
    """Scenarios, filtered and paginated; ``count`` is the total before pagination. The score
    filters (``hausdorff_min``, ``hausdorff_max``, ``compliant``) need ``planner`` (422 without
    it) and use that planner's newest scored configuration; 404 for an unknown dataset."""
    try:
        page = scenarios.list_scenarios(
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
    finally:
        # Give the connection back here, in the worker thread: left to the dependency, the
        # close is one more thread-pool hop after the response, on the busiest request.
        session.close()
    # The items already are ScenarioPublic's JSON (the use case's one serialisation), so they
    # skip the response model's validation (about a third of this busy request's time); the
    # schema stays documented by response_model. ``hausdorff`` is null without a planner,
    # as the model's default gives it.
    for d in page.items:
        d.setdefault("hausdorff", None)
    return JSONResponse({"data": page.items, "count": page.total})


@router.get(
    "/{id}",
    response_model=ScenarioDetailPublic,
    summary="One scenario with its scores",
    responses=responses(404, 422),
)
def read_scenario(
    session: SessionDep, engine: EngineDep, id: Annotated[int, id_path("scenario", 42)]
) -> Any:
    """One scenario: goal, the human demonstration (robot frame at t) and every stored score."""
    return scenarios.get_scenario(session, engine, id)


@router.get(
    "/{id}/bev.png",
    response_class=Response,
    summary="Bird's-eye view (PNG)",
    responses={
        200: {
            "content": {"image/png": {"schema": {"type": "string", "format": "binary"}}},
            "description": "bird's-eye view",
        },
        **responses(404, 422),
    },
)
def read_scenario_bev(
    engine: EngineDep,
    id: Annotated[int, id_path("scenario", 42)],
    *,
    planners: Annotated[
        str | None,
        Query(
            description="comma-separated planners, run now (404 for one not installed)",
            examples=["move_base,cohan"],
        ),
    ] = None,
    layers: Annotated[
        str,
        Query(
            description="comma-separated: costmap, people, lidar (empty: the demonstration only)",
            pattern=LAYERS_PATTERN,
            examples=["costmap,people,lidar"],
        ),
    ] = "costmap,people,lidar",
) -> Response:
    """Server-rendered bird's-eye view: demonstration (green), plans, costmap, people, LiDAR."""
    png = planning.bev_png(engine, id, _csv(planners), _csv(layers))
    return Response(content=png, media_type="image/png")
