from __future__ import annotations

from typing import Annotated, Any

from fastapi import APIRouter, Response

from server.api.deps import ApiSettingsDep, ExperimenterDep, SessionDep
from server.api.errors import BODY, responses
from server.api.models import (
    LIMIT,
    OFFSET,
    AnnotationCreate,
    AnnotationPublic,
    AnnotationsPublic,
    AnnotationTagsPublic,
    AnnotationUpdate,
    id_path,
    id_query,
    text_query,
)
from server.usecases import annotations

router = APIRouter(prefix="/annotations", tags=["annotations"])
AnnotationId = Annotated[int, id_path("annotation")]


@router.get(
    "", response_model=AnnotationsPublic, summary="List annotations", responses=responses(422)
)
def read_annotations(
    session: SessionDep,
    *,
    scenario_id: Annotated[int | None, id_query("the scenario's id", 42)] = None,
    bag_id: Annotated[
        int | None, id_query("the bag's id: its ranges and its scenarios' annotations")
    ] = None,
    tag: Annotated[str | None, text_query("has this tag", "cuts_corner")] = None,
    author: Annotated[str | None, text_query("token name", "alice")] = None,
    limit: Annotated[int, LIMIT] = 50,
    offset: Annotated[int, OFFSET] = 0,
) -> Any:
    """Annotations, newest first, filtered and paginated; ``count`` is the total before paging."""
    data, count = annotations.list_annotations(
        session,
        scenario_id=scenario_id,
        bag_id=bag_id,
        tag=tag,
        author=author,
        limit=limit,
        offset=offset,
    )
    return {"data": data, "count": count}


@router.get("/tags", response_model=AnnotationTagsPublic, summary="The tag vocabulary")
def read_annotation_tags(settings: ApiSettingsDep) -> Any:
    """The failure-reason vocabulary (``SIDEWALK_ANNOTATION_TAGS``)."""
    tags = settings.annotation_tags
    return {"tags": tags, "open": annotations.OPEN_TAG in tags}


@router.post(
    "",
    response_model=AnnotationPublic,
    status_code=201,
    summary="Annotate a scenario or a bag range",
    responses=responses(401, 403, 404, *BODY),
)
def create_annotation(
    session: SessionDep, settings: ApiSettingsDep, token: ExperimenterDep, body: AnnotationCreate
) -> Any:
    """Annotate a scenario, or a bag's time range; needs an ``experimenter`` token (its name
    becomes the author). 404 for an unknown scenario or bag; 422 for two targets or none, a
    range outside the bag, an unknown tag (closed vocabulary) or neither tags nor a note."""
    return annotations.create_annotation(
        session,
        author=token.name,
        vocabulary=settings.annotation_tags,
        scenario_id=body.scenario_id,
        bag_id=body.bag_id,
        t_start=body.t_start,
        t_end=body.t_end,
        tags=body.tags,
        note=body.note,
    )


@router.get(
    "/{id}",
    response_model=AnnotationPublic,
    summary="One annotation",
    responses=responses(404, 422),
)
def read_annotation(session: SessionDep, id: AnnotationId) -> Any:
    """One annotation."""
    return annotations.get_annotation(session, id)


@router.patch(
    "/{id}",
    response_model=AnnotationPublic,
    summary="Edit an annotation",
    responses=responses(401, 403, 404, *BODY),
)
def update_annotation(
    session: SessionDep,
    settings: ApiSettingsDep,
    token: ExperimenterDep,
    id: AnnotationId,
    body: AnnotationUpdate,
) -> Any:
    """Change the tags and/or the note. Only the annotation's author (the token that wrote it)
    or an ``admin`` may: any other token gets 403 naming the author."""
    return annotations.update_annotation(
        session,
        id,
        token=token,
        vocabulary=settings.annotation_tags,
        tags=body.tags,
        note=body.note,
    )


@router.delete(
    "/{id}",
    status_code=204,
    response_class=Response,
    summary="Delete an annotation",
    responses=responses(401, 403, 404, 422),
)
def delete_annotation(session: SessionDep, token: ExperimenterDep, id: AnnotationId) -> Response:
    """Delete an annotation. Only its author or an ``admin`` may: any other token gets 403
    naming the author."""
    annotations.delete_annotation(session, id, token=token)
    return Response(status_code=204)
