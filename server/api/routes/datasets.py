from __future__ import annotations

from typing import Any

from fastapi import APIRouter

from server.api import services
from server.api.deps import SessionDep
from server.api.errors import responses
from server.api.models import DatasetPublic, DatasetsPublic

router = APIRouter(prefix="/datasets", tags=["datasets"])


@router.get("", response_model=DatasetsPublic)
def read_datasets(session: SessionDep) -> Any:
    """Every dataset with its number of bags and scenarios; ``synthetic`` marks generated data."""
    data = services.list_datasets(session)
    return {"data": data, "count": len(data)}


@router.get("/{id}", response_model=DatasetPublic, responses=responses(404))
def read_dataset(session: SessionDep, id: int) -> Any:
    """One dataset by id."""
    return services.get_dataset(session, id)
