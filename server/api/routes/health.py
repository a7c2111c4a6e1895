from __future__ import annotations

from typing import Any

from fastapi import APIRouter
from fastapi.responses import JSONResponse

from server.api.deps import EngineDep
from server.api.models import HealthPublic

router = APIRouter(tags=["health"])


@router.get("/healthz", response_model=HealthPublic)
def read_health(engine: EngineDep) -> Any:
    """Liveness and the database's migration revision (open to everyone)."""
    from alembic.runtime.migration import MigrationContext

    try:
        with engine.connect() as conn:
            revision = MigrationContext.configure(conn).get_current_revision()
    except Exception as exc:  # the database being down is what this endpoint reports
        body = {"status": "error", "database": f"error: {type(exc).__name__}", "revision": None}
        return JSONResponse(body, status_code=503)
    return {"status": "ok", "database": "ok", "revision": revision}
