from __future__ import annotations

from typing import Annotated, Any

from fastapi import APIRouter

from server.api.deps import SessionDep
from server.api.errors import responses
from server.api.models import DatasetPublic, DatasetsPublic, id_path
from server.usecases import datasets

router = APIRouter(prefix="/datasets", tags=["datasets"])


@router.get("", response_model=DatasetsPublic, summary="List datasets")
def read_datasets(session: SessionDep) -> Any:
    """Every dataset with its number of bags and scenarios; ``synthetic`` marks generated data."""
    data = datasets.list_datasets(session)
    return {"data": data, "count": len(data)}


@router.get(
    "/{id}", response_model=DatasetPublic, summary="One dataset", responses=responses(404, 422)
)
def read_dataset(session: SessionDep, id: Annotated[int, id_path("dataset")]) -> Any:
    """One dataset by id, with its number of bags and scenarios."""
    return datasets.get_dataset(session, id)
