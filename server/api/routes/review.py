"""The review dashboard's failure queue (``/review``): filtered scenario lists sorted by a
planner's Hausdorff, and seeded random samples of them with a tally of annotation tags."""

from __future__ import annotations

from typing import Annotated, Any

from fastapi import APIRouter, Depends, Query, Response

from server.api.deps import SessionDep
from server.api.errors import responses
from server.api.models import LIMIT, OFFSET, id_query, text_query
from server.api.review_models import ReviewQueuePublic, ReviewSamplePublic
from server.usecases import review_queue
from server.usecases.review_queue import MAX_SAMPLE, Outcome, QueueFilter, Sort

router = APIRouter(prefix="/review", tags=["review"])

_METRES = "metres, inclusive"


def queue_filter(
    *,
    dataset: Annotated[str | None, text_query("dataset name", "demo-campus")] = None,
    bag_id: Annotated[int | None, id_query("the bag's id")] = None,
    robot: Annotated[str | None, text_query("jackal or spot", "jackal")] = None,
    label: Annotated[str | None, text_query("a SCAND tag or a situation", "Sidewalk")] = None,
    planner: Annotated[
        str | None, text_query("whose scores filter and sort (newest config)", "move_base")
    ] = None,
    planner_config_id: Annotated[
        int | None, id_query("this planner configuration instead of the newest", 2)
    ] = None,
    hausdorff_min: Annotated[
        float | None, Query(ge=0, description=f"{_METRES}; needs planner", examples=[3.0])
    ] = None,
    hausdorff_max: Annotated[
        float | None, Query(ge=0, description=f"{_METRES}; needs planner", examples=[10.0])
    ] = None,
    outcome: Annotated[
        Outcome | None,
        Query(
            description="compliant: Hausdorff <= ε; not_compliant: > ε; deviation: > 3 m "
            "(SIDEWALK_EPS_M, SIDEWALK_DEVIATION_M); needs planner",
            examples=["deviation"],
        ),
    ] = None,
    annotated: Annotated[
        bool | None,
        Query(description="an annotation covers the scenario (or not)", examples=[False]),
    ] = None,
    annotation_tag: Annotated[
        str | None, text_query("an annotation covering it has this tag", "cuts_corner")
    ] = None,
    vs_planner: Annotated[
        str | None, text_query("a second planner, for disagreement filters", "hybrid")
    ] = None,
    vs_hausdorff_min: Annotated[
        float | None, Query(ge=0, description=f"{_METRES}; needs vs_planner", examples=[0.0])
    ] = None,
    vs_hausdorff_max: Annotated[
        float | None, Query(ge=0, description=f"{_METRES}; needs vs_planner", examples=[1.0])
    ] = None,
) -> QueueFilter:
    return QueueFilter(
        dataset=dataset,
        bag_id=bag_id,
        robot=robot,
        label=label,
        planner=planner,
        planner_config_id=planner_config_id,
        hausdorff_min=hausdorff_min,
        hausdorff_max=hausdorff_max,
        outcome=outcome,
        annotated=annotated,
        annotation_tag=annotation_tag,
        vs_planner=vs_planner,
        vs_hausdorff_min=vs_hausdorff_min,
        vs_hausdorff_max=vs_hausdorff_max,
    )


FilterDep = Annotated[QueueFilter, Depends(queue_filter)]
SampleN = Annotated[int, Query(ge=1, le=MAX_SAMPLE, description="sample size", examples=[50])]
Seed = Annotated[int, Query(ge=0, le=2**31 - 1, description="the random draw's seed", examples=[1])]


@router.get(
    "/queue",
    response_model=ReviewQueuePublic,
    summary="The failure queue: filtered scenarios, worst first",
    responses=responses(404, 422),
)
def read_queue(
    session: SessionDep,
    f: FilterDep,
    *,
    sort: Annotated[
        Sort | None,
        Query(
            description="worst (Hausdorff descending; the default with a planner), best, or "
            "time (bag, then t; the default without)",
            examples=["worst"],
        ),
    ] = None,
    limit: Annotated[int, LIMIT] = 50,
    offset: Annotated[int, OFFSET] = 0,
) -> Any:
    """Scenarios of the filter, one page at a time; ``count`` is the total. The score filters
    need ``planner`` (422 without it) and use its newest scored configuration, or
    ``planner_config_id``; ``vs_planner`` with ``vs_hausdorff_min``/``_max`` adds a second
    planner's range, e.g. move_base > 3 m while hybrid <= 1 m. 404 for an unknown dataset or
    planner configuration."""
    return review_queue.list_queue(session, f, sort=sort, limit=limit, offset=offset)


@router.get(
    "/sample",
    response_model=ReviewSamplePublic,
    summary="A seeded random sample of the queue, with its annotation-tag tally",
    responses=responses(404, 422),
)
def read_sample(session: SessionDep, f: FilterDep, n: SampleN = 50, seed: Seed = 1) -> Any:
    """``n`` scenarios drawn at random from the filter's queue (the same filter, data, ``n``
    and ``seed`` give the same sample in the same order), and how many of them carry each
    annotation tag (``(not annotated)`` for those without any)."""
    return review_queue.sample_queue(session, f, n=n, seed=seed)


_TALLY_EXAMPLE = (
    ",".join(review_queue.TALLY_COLUMNS)
    + "\ncuts_corner,12,24.0,50,231,1,move_base,True\n(not annotated),13,26.0,50,231,1,"
    "move_base,True\n"
)


@router.get(
    "/sample/tally.csv",
    response_class=Response,
    summary="A sample's annotation-tag tally as CSV",
    responses={
        200: {
            "description": "one row per tag",
            "content": {"text/csv": {"schema": {"type": "string"}, "example": _TALLY_EXAMPLE}},
        },
        **responses(404, 422),
    },
)
def read_sample_tally_csv(
    session: SessionDep, f: FilterDep, n: SampleN = 50, seed: Seed = 1
) -> Response:
    """The tally of ``/review/sample`` (same parameters) as CSV, with the sample's size,
    population, seed, planner and whether the data is SYNTHETIC on every row."""
    sample = review_queue.sample_queue(session, f, n=n, seed=seed)
    name = f"{f.dataset or 'all'}-sample-{sample['n']}-seed-{seed}-tally.csv"
    safe = "".join(c if c.isascii() and c.isalnum() or c in "-_." else "_" for c in name)
    return Response(
        review_queue.tally_csv(sample),
        media_type="text/csv",
        headers={"Content-Disposition": f'attachment; filename="{safe}"'},
    )
