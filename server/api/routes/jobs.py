from __future__ import annotations

import asyncio
import json
from collections.abc import AsyncIterator
from typing import Annotated, Any

import anyio
from fastapi import APIRouter, Query, Request, Response
from fastapi.encoders import jsonable_encoder
from fastapi.sse import EventSourceResponse
from sqlmodel import Session

from server.api.admin_models import EvaluateJobCreate, JobPublic, JobsPublic
from server.api.deps import AdminDep, ApiSettingsDep, EngineDep, SessionDep
from server.api.errors import BODY, responses
from server.api.models import CompliancePublic, id_path
from server.db.models import JOB_FINAL_STATES, JobKind, JobStatus
from server.eval.evaluate import PlannerSpec
from server.jobs import store

router = APIRouter(prefix="/jobs", tags=["jobs"])
_WRITE = responses(401, 403, 404, 409, 429, *BODY)
JobId = Annotated[int, id_path("job", 7)]


@router.post("", response_model=JobPublic, status_code=202, responses=_WRITE)
def create_job(
    session: SessionDep, settings: ApiSettingsDep, token: AdminDep, body: EvaluateJobCreate
) -> Any:
    """Queue a batch evaluation (dataset × planner configurations); needs an ``admin`` token.

    Answers 202 with the job at once; follow it with ``GET /jobs/{id}`` or the event stream
    ``GET /jobs/{id}/events``. Scenarios already scored with a configuration are not run
    again, so re-posting a finished job costs nothing.
    """
    job = store.create_evaluate_job(
        session,
        body.dataset,
        [PlannerSpec(p.name, tuple(sorted(p.params.items()))) for p in body.planners],
        created_by=token.name,
        max_queued=settings.jobs_max_queued,
    )
    assert job.id is not None
    return store.view(session, job.id)


@router.get("", response_model=JobsPublic, responses=responses(422))
def read_jobs(
    session: SessionDep,
    *,
    status: Annotated[JobStatus | None, Query(examples=["running"])] = None,
    kind: Annotated[JobKind | None, Query(examples=["evaluate"])] = None,
    limit: Annotated[int, Query(ge=1, le=500, examples=[50])] = 50,
    offset: Annotated[int, Query(ge=0, le=2**31 - 1, examples=[0])] = 0,
) -> Any:
    """Jobs, newest first; ``count`` is the total before paging."""
    data, count = store.list_views(session, status=status, kind=kind, limit=limit, offset=offset)
    return {"data": data, "count": count}


@router.get("/{id}", response_model=JobPublic, responses=responses(404, 422))
def read_job(session: SessionDep, id: JobId) -> Any:
    """One job with its progress: done, total, rate (per second) and ETA (seconds)."""
    return store.view(session, id)


@router.post("/{id}/cancel", response_model=JobPublic, status_code=202, responses=_WRITE)
def cancel_job(session: SessionDep, request: Request, _token: AdminDep, id: JobId) -> Any:
    """Cancel a job; needs an ``admin`` token. A queued job is cancelled at once, a running one
    within seconds (scores already stored stay stored). 409 when it has already ended."""
    store.request_cancel(session, id)
    runner = getattr(request.app.state, "runner", None)
    if runner is not None:
        runner.cancel(id)
    return store.view(session, id)


@router.get("/{id}/results", response_model=CompliancePublic, responses=responses(404, 422))
def read_job_results(session: SessionDep, engine: EngineDep, id: JobId) -> Any:
    """The compliance table of an evaluate job's planner configurations over what is scored
    so far (complete once the job is ``done``); CSV/Parquet exports are under ``/results``."""
    return store.job_results(session, engine, id)


@router.get(
    "/{id}/events",
    # Not response_class=EventSourceResponse: FastAPI then wants a generator endpoint, which
    # could no longer answer 404 with the error format before the stream starts.
    response_class=Response,
    responses={
        200: {
            "description": "`text/event-stream`: a `progress` event (a job, as JSON) whenever it "
            "changes, then one `end` event when it has ended",
            "content": {
                "text/event-stream": {"example": 'event: progress\nid: 1\ndata: {"id": 7}\n\n'}
            },
        },
        **responses(404, 422),
    },
)
async def read_job_events(
    engine: EngineDep,
    id: JobId,
    interval_s: Annotated[float, Query(ge=0.1, le=60, description="polling period")] = 1.0,
    timeout_s: Annotated[
        float, Query(gt=0, le=86400, description="close the stream after this long")
    ] = 3600.0,
) -> EventSourceResponse:
    """Server-Sent Events of a job's progress, for browsers' ``EventSource``."""

    def fetch() -> dict[str, Any]:
        with Session(engine) as session:
            return jsonable_encoder(store.view(session, id))

    first = await anyio.to_thread.run_sync(fetch)  # 404 before the stream starts

    async def stream() -> AsyncIterator[str]:
        view, last, n = first, None, 0
        deadline = anyio.current_time() + timeout_s
        while True:
            # ``heartbeat_at`` changes every beat; only real progress makes an event.
            key = {
                k: v for k, v in view.items() if k not in ("heartbeat_at", "rate_per_s", "eta_s")
            }
            if key != last:
                n += 1
                last = key
                yield f"event: progress\nid: {n}\ndata: {json.dumps(view)}\n\n"
            if view["status"] in JOB_FINAL_STATES:
                yield f"event: end\nid: {n + 1}\ndata: {json.dumps(view)}\n\n"
                return
            if anyio.current_time() > deadline:
                return
            await asyncio.sleep(interval_s)
            view = await anyio.to_thread.run_sync(fetch)

    return EventSourceResponse(stream(), headers={"Cache-Control": "no-cache"})
