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
from server.api import errors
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
    scenarios,
    tokens,
)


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
    are exempt, so a dashboard's open streams never starve requests.
    """

    def __init__(self, app: ASGIApp, limit: int) -> None:
        self.app = app
        self.limit = limit
        self._sem: asyncio.Semaphore | None = None

    async def __call__(self, scope: Scope, receive: Receive, send: Send) -> None:
        if scope["type"] != "http" or scope["path"].endswith("/events"):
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
    )
    app.state.api_settings = settings
    errors.install(app)
    app.add_middleware(BodySizeLimit, max_bytes=settings.max_body_bytes)
    app.add_middleware(InFlightLimit, limit=settings.max_in_flight)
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
        planners,
        results,
        annotations,
        jobs,
        tokens,
    ):
        api.include_router(module.router)
    app.include_router(api)
    return app


def __getattr__(name: str) -> Any:  # ``uvicorn server.api.main:app`` without import side effects
    if name == "app":
        return create_app()
    raise AttributeError(name)
