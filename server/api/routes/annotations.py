from __future__ import annotations

from typing import Annotated, Any

from fastapi import APIRouter, Query, Response

from server.api import annotations
from server.api.deps import ApiSettingsDep, ExperimenterDep, SessionDep
from server.api.errors import responses
from server.api.models import (
    AnnotationCreate,
    AnnotationPublic,
    AnnotationsPublic,
    AnnotationTagsPublic,
    AnnotationUpdate,
)

router = APIRouter(prefix="/annotations", tags=["annotations"])
_WRITE = responses(401, 403, 404, 413, 422)


@router.get("", response_model=AnnotationsPublic, responses=responses(422))
def read_annotations(
    session: SessionDep,
    *,
    scenario_id: int | None = None,
    bag_id: Annotated[
        int | None, Query(description="the bag's ranges and its scenarios' annotations")
    ] = None,
    tag: Annotated[str | None, Query(examples=["cuts_corner"])] = None,
    author: Annotated[str | None, Query(description="token name")] = None,
    limit: Annotated[int, Query(ge=1, le=500)] = 50,
    offset: Annotated[int, Query(ge=0)] = 0,
) -> Any:
    """Annotations, newest first, filtered and paginated; ``count`` is the total before paging."""
    data, count = annotations.list_(
        session,
        scenario_id=scenario_id,
        bag_id=bag_id,
        tag=tag,
        author=author,
        limit=limit,
        offset=offset,
    )
    return {"data": data, "count": count}


@router.get("/tags", response_model=AnnotationTagsPublic)
def read_annotation_tags(settings: ApiSettingsDep) -> Any:
    """The failure-reason vocabulary (``SIDEWALK_ANNOTATION_TAGS``)."""
    tags = settings.annotation_tags
    return {"tags": tags, "open": annotations.OPEN_TAG in tags}


@router.post("", response_model=AnnotationPublic, status_code=201, responses=_WRITE)
def create_annotation(
    session: SessionDep, settings: ApiSettingsDep, token: ExperimenterDep, body: AnnotationCreate
) -> Any:
    """Annotate a scenario, or a bag's time range; needs an ``experimenter`` token (its name
    becomes the author)."""
    return annotations.create(session, body, token.name, settings.annotation_tags)


@router.get("/{id}", response_model=AnnotationPublic, responses=responses(404))
def read_annotation(session: SessionDep, id: int) -> Any:
    """One annotation."""
    return annotations.get(session, id)


@router.patch("/{id}", response_model=AnnotationPublic, responses=_WRITE)
def update_annotation(
    session: SessionDep,
    settings: ApiSettingsDep,
    _token: ExperimenterDep,
    id: int,
    body: AnnotationUpdate,
) -> Any:
    """Change the tags and/or the note; needs an ``experimenter`` token."""
    return annotations.update(session, id, body, settings.annotation_tags)


@router.delete(
    "/{id}", status_code=204, response_class=Response, responses=responses(401, 403, 404)
)
def delete_annotation(session: SessionDep, _token: ExperimenterDep, id: int) -> Response:
    """Delete an annotation; needs an ``experimenter`` token."""
    annotations.delete(session, id)
    return Response(status_code=204)
