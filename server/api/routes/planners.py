from __future__ import annotations

from typing import Any

from fastapi import APIRouter

from server.api import services
from server.api.deps import EngineDep, ExperimenterDep
from server.api.errors import responses
from server.api.models import PlannerPublic, PlannersPublic, PlanPublic, PlanRequest

router = APIRouter(prefix="/planners", tags=["planners"])


@router.get("", response_model=PlannersPublic)
def read_planners() -> Any:
    """Planners found through the ``sidewalk.planners`` entry points, with every parameter."""
    data = services.list_planners()
    return {"data": data, "count": len(data)}


@router.get("/{name}", response_model=PlannerPublic, responses=responses(404))
def read_planner(name: str) -> Any:
    """One planner and its parameters."""
    for p in services.list_planners():
        if p["name"] == name:
            return p
    services.build_planner(name)  # raises the 404 with the available names
    return None  # pragma: no cover


@router.post(
    "/{name}/plan", response_model=PlanPublic, responses=responses(401, 403, 404, 413, 422)
)
def create_plan(engine: EngineDep, _token: ExperimenterDep, name: str, plan_in: PlanRequest) -> Any:
    """Run a planner on one scenario now (nothing stored); needs an ``experimenter`` token."""
    return services.plan(engine, name, plan_in.scenario_id, plan_in.parameters)
