from __future__ import annotations

import asyncio
from typing import Annotated, Any

from fastapi import APIRouter, Path, Request, Response

from server.api.deps import ApiSettingsDep, EngineDep, ExperimenterDep, SessionDep
from server.api.errors import BODY, ApiError, responses
from server.api.models import PlannerPublic, PlannersPublic, PlanPublic, PlanRequest
from server.usecases import planning
from server.usecases.plan_now import PlanQueue

PLAN_CACHE_HEADER = "X-Sidewalk-Plan-Cache"  # "hit" or "miss"

router = APIRouter(prefix="/planners", tags=["planners"])

PlannerName = Annotated[
    str, Path(description="a planner of GET /planners", examples=["move_base", "straight_line"])
]


@router.get("", response_model=PlannersPublic, summary="List planners")
def read_planners() -> Any:
    """Planners found through the ``sidewalk.planners`` entry points, with every parameter."""
    data = planning.list_planners()
    return {"data": data, "count": len(data)}


@router.get(
    "/{name}", response_model=PlannerPublic, summary="One planner", responses=responses(404, 422)
)
def read_planner(name: PlannerName) -> Any:
    """One planner and its parameters with their types and defaults."""
    return planning.get_planner(name)


@router.post(
    "/{name}/plan",
    response_model=PlanPublic,
    summary="Plan one scenario now",
    responses=responses(401, 403, 404, *BODY, 429, 504),
)
async def create_plan(
    request: Request,
    response: Response,
    engine: EngineDep,
    settings: ApiSettingsDep,
    session: SessionDep,
    _token: ExperimenterDep,
    name: PlannerName,
    plan_in: PlanRequest,
) -> Any:
    """Run a planner on one scenario now and score it against the demonstration (nothing is
    stored); needs an ``experimenter`` token. The plan runs on the server's plan workers, never
    on the request's thread, so other requests go on meanwhile. The same plan asked again
    (scenario, planner configuration) answers from a cache: header ``X-Sidewalk-Plan-Cache``
    says ``hit`` or ``miss``. 404 for an unknown planner or scenario, 422 for a parameter the
    planner does not have or a value it refuses, 429 when every worker and queue place is
    taken, 504 past ``SIDEWALK_PLAN_TIMEOUT_S`` (the plan runs on and is cached)."""
    queue: PlanQueue = request.app.state.plan_queue
    # The token is checked: give the request's database connection back before waiting, so
    # waiting plans never hold connections the other requests need.
    session.close()
    future = queue.submit(engine, name, plan_in.scenario_id, plan_in.parameters)
    timeout_s = settings.plan_timeout_s
    try:
        # shield: a timeout gives up waiting without cancelling the run (another request may
        # share it, and its result goes into the cache).
        outcome = await asyncio.wait_for(asyncio.shield(asyncio.wrap_future(future)), timeout_s)
    except TimeoutError:
        raise ApiError(
            504,
            f"planner '{name}' on scenario {plan_in.scenario_id} did not finish within "
            f"{timeout_s:g} s (SIDEWALK_PLAN_TIMEOUT_S); it goes on running and its result is "
            "cached, so the same request later may answer at once",
            code="plan_timeout",
            detail={"planner": name, "scenario_id": plan_in.scenario_id, "timeout_s": timeout_s},
        ) from None
    response.headers[PLAN_CACHE_HEADER] = "hit" if outcome.cached else "miss"
    return outcome.plan
