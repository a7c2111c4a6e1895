from __future__ import annotations

from typing import Annotated, Any

from fastapi import APIRouter

from server.api.deps import SessionDep
from server.api.errors import responses
from server.api.models import BagPublic, BagsPublic, id_path, text_query
from server.usecases import datasets

router = APIRouter(prefix="/bags", tags=["bags"])


@router.get("", response_model=BagsPublic, summary="List bags", responses=responses(404, 422))
def read_bags(
    session: SessionDep,
    dataset: Annotated[str | None, text_query("dataset name", "demo-campus")] = None,
) -> Any:
    """Ingested bags (optionally of one dataset), with tags, warnings and situations; 404 for an
    unknown dataset."""
    data = datasets.list_bags(session, dataset)
    return {"data": data, "count": len(data)}


@router.get("/{id}", response_model=BagPublic, summary="One bag", responses=responses(404, 422))
def read_bag(session: SessionDep, id: Annotated[int, id_path("bag")]) -> Any:
    """One bag by id: robot, LiDAR, duration, SCAND tags, ingest warnings and situations."""
    return datasets.get_bag(session, id)
