from __future__ import annotations

from typing import Annotated, Any

from fastapi import APIRouter, Query

from server.api import services
from server.api.deps import SessionDep
from server.api.errors import responses
from server.api.models import BagPublic, BagsPublic

router = APIRouter(prefix="/bags", tags=["bags"])


@router.get("", response_model=BagsPublic, responses=responses(404))
def read_bags(
    session: SessionDep,
    dataset: Annotated[
        str | None, Query(description="dataset name", examples=["demo-campus"])
    ] = None,
) -> Any:
    """Ingested bags (optionally of one dataset), with tags, warnings and situations."""
    data = services.list_bags(session, dataset)
    return {"data": data, "count": len(data)}


@router.get("/{id}", response_model=BagPublic, responses=responses(404))
def read_bag(session: SessionDep, id: int) -> Any:
    """One bag by id."""
    return services.get_bag(session, id)
