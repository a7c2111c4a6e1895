from __future__ import annotations

from typing import Annotated, Any

from fastapi import APIRouter, Path

from server.api import services
from server.api.deps import EngineDep, ExperimenterDep
from server.api.errors import BODY, responses
from server.api.models import PlannerPublic, PlannersPublic, PlanPublic, PlanRequest

router = APIRouter(prefix="/planners", tags=["planners"])

PlannerName = Annotated[
    str, Path(description="a planner of GET /planners", examples=["move_base", "straight_line"])
]


@router.get("", response_model=PlannersPublic, summary="List planners")
def read_planners() -> Any:
    """Planners found through the ``sidewalk.planners`` entry points, with every parameter."""
    data = services.list_planners()
    return {"data": data, "count": len(data)}


@router.get(
    "/{name}", response_model=PlannerPublic, summary="One planner", responses=responses(404, 422)
)
def read_planner(name: PlannerName) -> Any:
    """One planner and its parameters with their types and defaults."""
    for p in services.list_planners():
        if p["name"] == name:
            return p
    services.build_planner(name)  # raises the 404 with the available names
    return None  # pragma: no cover


@router.post(
    "/{name}/plan",
    response_model=PlanPublic,
    summary="Plan one scenario now",
    responses=responses(401, 403, 404, *BODY),
)
def create_plan(
    engine: EngineDep, _token: ExperimenterDep, name: PlannerName, plan_in: PlanRequest
) -> Any:
    """Run a planner on one scenario now and score it against the demonstration (nothing is
    stored); needs an ``experimenter`` token. 404 for an unknown planner or scenario, 422 for a
    parameter the planner does not have or a value it refuses."""
    return services.plan(engine, name, plan_in.scenario_id, plan_in.parameters)
