from __future__ import annotations

from typing import Any

from fastapi import APIRouter
from fastapi.responses import JSONResponse

from server.api.deps import EngineDep
from server.api.models import HealthPublic

router = APIRouter(tags=["health"])


@router.get(
    "/healthz",
    response_model=HealthPublic,
    summary="Liveness and database revision",
    responses={
        503: {
            "model": HealthPublic,
            "description": "the database is unreachable",
            "content": {
                "application/json": {
                    "example": {"status": "error", "database": "error: OperationalError"}
                }
            },
        }
    },
)
def read_health(engine: EngineDep) -> Any:
    """Liveness and the database's migration revision (open to everyone, even when the server
    binds a non-loopback address); 503 when the database is unreachable."""
    from alembic.runtime.migration import MigrationContext

    try:
        with engine.connect() as conn:
            revision = MigrationContext.configure(conn).get_current_revision()
    except Exception as exc:  # the database being down is what this endpoint reports
        body = {"status": "error", "database": f"error: {type(exc).__name__}", "revision": None}
        return JSONResponse(body, status_code=503)
    return {"status": "ok", "database": "ok", "revision": revision}
