from __future__ import annotations

from typing import Any

from fastapi import APIRouter

from server.api.admin_models import DataRootsPublic, ImportCreate, JobPublic
from server.api.deps import AdminDep, ApiSettingsDep, SessionDep
from server.api.errors import BODY, responses
from server.jobs import store

router = APIRouter(prefix="/datasets", tags=["datasets"])


@router.get("/roots", response_model=DataRootsPublic, responses=responses(401, 403))
def read_data_roots(settings: ApiSettingsDep, _token: AdminDep) -> Any:
    """The folders imports may read from (``SIDEWALK_DATA_ROOTS``); needs an ``admin`` token."""
    return {"roots": [str(r) for r in settings.data_roots]}


@router.post(
    "/import",
    response_model=JobPublic,
    status_code=202,
    responses=responses(401, 403, 404, 429, *BODY),
)
def import_bags(
    session: SessionDep, settings: ApiSettingsDep, token: AdminDep, body: ImportCreate
) -> Any:
    """Ingest a bag or a folder of bags from inside a data root, as a job; needs ``admin``.

    The path is resolved (``..`` collapsed, symlinks followed) before it is checked: anything
    outside the roots is a 403, whether or not it exists. Follow the ingest with
    ``GET /jobs/{id}``; bags already ingested unchanged are skipped.
    """
    job = store.create_import_job(
        session,
        body.path,
        body.dataset,
        roots=settings.data_roots,
        created_by=token.name,
        max_queued=settings.jobs_max_queued,
    )
    assert job.id is not None
    return store.view(session, job.id)
