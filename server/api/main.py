"""The FastAPI application: ``create_app()`` (``sidewalk serve`` runs it with uvicorn)."""

from __future__ import annotations

import asyncio
from collections.abc import AsyncIterator
from contextlib import asynccontextmanager
from typing import Any

from fastapi import APIRouter, Depends, FastAPI
from fastapi.routing import APIRoute
from starlette.types import ASGIApp, Message, Receive, Scope, Send

from server import __version__
from server.api import errors, web
from server.api.config import ApiSettings
from server.api.deps import access_guard
from server.api.routes import (
    annotations,
    bags,
    datasets,
    health,
    imports,
    jobs,
    planners,
    results,
    review,
    scenarios,
    scenes,
    session,
    timeline,
    tokens,
)
from server.usecases.plan_now import PlanQueue, PlanQueueConfig

# The REST API lives under one versioned prefix so the dashboard can own every other path
# (its routes are deep links); /healthz stays at the root for load balancers and scripts.
API_PREFIX = "/api/v1"


def custom_generate_unique_id(route: APIRoute) -> str:
    return f"{route.tags[0]}-{route.name}" if route.tags else route.name


class BodySizeLimit:
    """413 for a request body over ``max_bytes`` (by Content-Length, or as it streams)."""

    def __init__(self, app: ASGIApp, max_bytes: int) -> None:
        self.app = app
        self.max_bytes = max_bytes

    async def __call__(self, scope: Scope, receive: Receive, send: Send) -> None:
        if scope["type"] != "http":
            await self.app(scope, receive, send)
            return
        too_big = f"request body over {self.max_bytes} bytes"
        length = dict(scope["headers"]).get(b"content-length")
        if length is not None and length.isdigit() and int(length) > self.max_bytes:
            await errors.error_response(413, too_big)(scope, receive, send)
            return
        seen = 0

        async def limited() -> Message:
            nonlocal seen
            message = await receive()
            if message["type"] == "http.request":
                seen += len(message.get("body", b""))
                if seen > self.max_bytes:
                    raise errors.ApiError(413, too_big)
            return message

        await self.app(scope, limited, send)


class InFlightLimit:
    """At most ``limit`` requests inside the app at once; the others wait their turn.

    Each request holds at most one pooled database connection, but FastAPI runs a sync
    dependency, the endpoint and the response check as separate thread-pool steps, and a
    request keeps its connection between them. Unbounded, a burst of requests can hold every
    connection while waiting for a thread whose holder waits for a connection: a stall until
    the pool's 30 s timeout, then 500s (seen at 100 clients). Bounded below the pool's size,
    every admitted request can finish. Event streams hold no connection between polls and
    are exempt, so a dashboard's open streams never starve requests. "Plan now" requests
    (``.../plan``) wait for a plan worker holding no connection, so they have places of
    their own, ``plan_limit``: slow plans never take the places other requests need.
    """

    def __init__(self, app: ASGIApp, limit: int, plan_limit: int | None = None) -> None:
        self.app = app
        self.limit = limit
        self.plan_limit = plan_limit or limit
        self._sem: asyncio.Semaphore | None = None
        self._plan_sem: asyncio.Semaphore | None = None

    async def __call__(self, scope: Scope, receive: Receive, send: Send) -> None:
        if scope["type"] != "http" or scope["path"].endswith("/events"):
            await self.app(scope, receive, send)
            return
        if scope["path"].endswith("/plan"):
            if self._plan_sem is None:
                self._plan_sem = asyncio.Semaphore(self.plan_limit)
            async with self._plan_sem:
                await self.app(scope, receive, send)
            return
        if self._sem is None:
            self._sem = asyncio.Semaphore(self.limit)
        async with self._sem:
            await self.app(scope, receive, send)


@asynccontextmanager
async def lifespan(app: FastAPI) -> AsyncIterator[None]:
    """Migrate the database, then run the job runner (it resumes orphaned jobs) until exit."""
    from server.db import migrate

    migrate.upgrade()
    settings: ApiSettings = app.state.api_settings
    runner = None
    if settings.run_jobs:
        from server.db.engine import get_engine
        from server.jobs.runner import JobRunner
        from server.settings import get_settings

        runner = JobRunner(get_engine(), get_settings().home, settings.runner_config())
        runner.start()
    app.state.runner = runner
    try:
        yield
    finally:
        if runner is not None:
            runner.stop()
        app.state.plan_queue.close()
        from server.viz.export import close_viewers

        close_viewers(app.state)  # the viser servers started on first use, if any


def create_app(settings: ApiSettings | None = None) -> FastAPI:
    """The Sidewalk REST API. ``settings`` defaults to the environment (``SIDEWALK_API_*``)."""
    settings = settings or ApiSettings.from_settings()
    app = FastAPI(
        title="Sidewalk",
        version=__version__,
        description=(
            "Does a planner drive like a human? Datasets, bags, the paper's scenarios, planners "
            "and Hausdorff compliance. Results over generated data are marked `synthetic`."
        ),
        lifespan=lifespan,
        generate_unique_id_function=custom_generate_unique_id,
        openapi_url=f"{API_PREFIX}/openapi.json",
        docs_url=f"{API_PREFIX}/docs",
        redoc_url=None,
    )
    app.state.api_settings = settings
    app.state.plan_queue = PlanQueue(
        PlanQueueConfig(
            workers=settings.plan_workers,
            max_queued=settings.plan_max_queued,
            cache_size=settings.plan_cache_size,
        )
    )
    errors.install(app)
    app.add_middleware(BodySizeLimit, max_bytes=settings.max_body_bytes)
    # Plan requests get as many places of their own: past the plan queue's bound they are
    # refused at once (429), not left waiting here.
    app.add_middleware(
        InFlightLimit, limit=settings.max_in_flight, plan_limit=settings.max_in_flight
    )
    if settings.cors_origins:
        from fastapi.middleware.cors import CORSMiddleware

        app.add_middleware(
            CORSMiddleware,
            allow_origins=settings.cors_origins,
            allow_methods=["*"],
            allow_headers=["Authorization", "Content-Type"],
        )
    app.include_router(health.router)
    api = APIRouter(dependencies=[Depends(access_guard)], responses=errors.responses(401))
    # imports before datasets: /datasets/roots and /datasets/import are not /datasets/{id}.
    for module in (
        imports,
        datasets,
        bags,
        scenarios,
        scenes,
        timeline,
        planners,
        results,
        annotations,
        jobs,
        tokens,
        review,
        session,
    ):
        api.include_router(module.router)
    app.include_router(api, prefix=API_PREFIX)
    # Signing in and out carry no credentials of their own, so no access guard (session.py).
    app.include_router(session.sign_in_router, prefix=API_PREFIX)
    web.install(app, API_PREFIX)  # last: the dashboard answers every other GET
    return app


def __getattr__(name: str) -> Any:  # ``uvicorn server.api.main:app`` without import side effects
    if name == "app":
        return create_app()
    raise AttributeError(name)
