from __future__ import annotations

from typing import Any

from fastapi import APIRouter

from server.api import services
from server.api.admin_models import DataRootsPublic, ImportCreate, JobPublic
from server.api.deps import AdminDep, ApiSettingsDep, SessionDep
from server.api.errors import BODY, ApiError, responses
from server.data.roots import OutsideRootsError, resolve_under_roots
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
    try:
        path = resolve_under_roots(body.path, settings.data_roots)
    except OutsideRootsError as exc:
        raise ApiError(403, f"path: {exc}", code="outside_data_roots") from exc
    except FileNotFoundError as exc:
        raise ApiError(404, f"path: {exc}") from exc
    except ValueError as exc:
        raise ApiError(422, f"path: {exc}") from exc
    if path.is_file() and path.suffix != ".bag":
        raise ApiError(422, f"path: '{body.path}' is not a .bag file or a folder")
    with services.job_request_errors():
        job = store.create_ingest_job(
            session,
            [path],
            body.dataset,
            created_by=token.name,
            max_queued=settings.jobs_max_queued,
        )
    return store.job_view(job, synthetic=store.job_synthetic(session, job))
