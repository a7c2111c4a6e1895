"""The review dashboard's failure queue: scenarios filtered by scores, labels and annotations,
worst first, and seeded random samples of them with a tally of their annotation tags.

One filter (:class:`QueueFilter`) serves the list (``/review/queue``), the sample
(``/review/sample``) and its CSV. The score filters use one planner configuration (the
planner's newest scored one unless ``planner_config_id`` names another), so the list, the
CDF and the compliance table of the same configuration agree. "Planner disagreement" is a
second configuration's Hausdorff range (``vs_planner``), e.g. ``move_base`` > 3 m while
``hybrid`` <= 1 m.

A scenario is annotated when an annotation targets it, or targets a time range of its bag
that covers its t. Annotation tags are a JSON list, which SQLite and PostgreSQL query
differently; annotations are written by people (few next to scores), so tag matches are
found in Python and the queue filters on their ids in SQL.
"""

from __future__ import annotations

import csv
import io
import random
from collections import Counter
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any, Literal, get_args

from sqlalchemy import ColumnElement, and_, false, or_
from sqlalchemy.orm import aliased
from sqlmodel import Session, col, func, select

from server.db.models import Annotation, Bag, Dataset, PlannerConfig, Scenario, ScenarioLabel, Score
from server.usecases.datasets import find_dataset
from server.usecases.errors import InvalidInput, NotFound
from server.usecases.jsonable import finite
from server.usecases.scenarios import newest_config_id

Outcome = Literal["compliant", "not_compliant", "deviation"]
OUTCOMES: tuple[str, ...] = get_args(Outcome)
Sort = Literal["worst", "best", "time"]
SORTS: tuple[str, ...] = get_args(Sort)
MAX_SAMPLE = 1000  # scenarios in one sample: a reviewer steps through them by hand
TALLY_COLUMNS = (
    "tag", "n_scenarios", "pct_of_sample", "sample_size", "population", "seed", "planner",
    "synthetic",
)  # fmt: skip
NOT_ANNOTATED = "(not annotated)"  # the tally's row for sampled scenarios without annotations


@dataclass(frozen=True)
class QueueFilter:
    """Which scenarios the queue holds; None leaves a criterion out."""

    dataset: str | None = None
    bag_id: int | None = None
    robot: str | None = None
    label: str | None = None  # a SCAND bag tag or a situation covering t
    planner: str | None = None  # whose scores filter and sort (its newest scored config)
    planner_config_id: int | None = None  # this config instead of the planner's newest
    hausdorff_min: float | None = None  # m, inclusive
    hausdorff_max: float | None = None  # m, inclusive
    outcome: Outcome | None = None  # compliant: <= ε; not_compliant: > ε; deviation: > 3 m
    annotated: bool | None = None
    annotation_tag: str | None = None
    vs_planner: str | None = None  # a second planner (its newest scored config)
    vs_hausdorff_min: float | None = None  # m, inclusive, of vs_planner
    vs_hausdorff_max: float | None = None  # m, inclusive, of vs_planner


@dataclass(frozen=True)
class _Resolved:
    """A filter's planner configurations, looked up once."""

    config_id: int | None
    planner: str | None
    vs_config_id: int | None
    empty: bool  # a named planner has no scores: nothing can match


def _resolve(session: Session, f: QueueFilter) -> _Resolved:
    score_filters = (
        f.hausdorff_min is not None or f.hausdorff_max is not None or f.outcome is not None
    )
    if score_filters and f.planner is None and f.planner_config_id is None:
        raise InvalidInput(
            "hausdorff_min, hausdorff_max and outcome filter by a planner's scores: "
            "add planner=NAME (or planner_config_id=ID)",
            detail=[{"loc": ["query", "planner"], "msg": "required with score filters"}],
        )
    vs_filters = f.vs_hausdorff_min is not None or f.vs_hausdorff_max is not None
    if vs_filters and f.vs_planner is None:
        raise InvalidInput(
            "vs_hausdorff_min and vs_hausdorff_max filter by a second planner: add vs_planner=NAME",
            detail=[{"loc": ["query", "vs_planner"], "msg": "required with vs_hausdorff_*"}],
        )
    for lo, hi, name in (
        (f.hausdorff_min, f.hausdorff_max, "hausdorff"),
        (f.vs_hausdorff_min, f.vs_hausdorff_max, "vs_hausdorff"),
    ):
        if lo is not None and hi is not None and lo > hi:
            raise InvalidInput(
                f"{name}_min ({lo:g} m) is above {name}_max ({hi:g} m): nothing can match",
                detail=[{"loc": ["query", f"{name}_min"], "msg": f"must be <= {name}_max"}],
            )
    planner = f.planner
    config_id: int | None = None
    empty = False
    if f.planner_config_id is not None:
        pc = session.get(PlannerConfig, f.planner_config_id)
        if pc is None:
            raise NotFound(f"no planner configuration with id {f.planner_config_id}")
        if f.planner is not None and pc.planner != f.planner:
            raise InvalidInput(
                f"planner_config_id {f.planner_config_id} is a configuration of "
                f"'{pc.planner}', not of planner '{f.planner}'",
                detail=[{"loc": ["query", "planner_config_id"], "msg": "of another planner"}],
            )
        config_id, planner = pc.id, pc.planner
    elif f.planner is not None:
        config_id = newest_config_id(session, f.planner)
        empty = config_id is None
    vs_config_id: int | None = None
    if f.vs_planner is not None:
        vs_config_id = newest_config_id(session, f.vs_planner)
        empty = empty or vs_config_id is None
    return _Resolved(config_id, planner, vs_config_id, empty)


def _tagged_annotation_ids(session: Session, tag: str) -> list[int]:
    rows = session.exec(select(Annotation.id, Annotation.tags)).all()
    return [int(i) for i, tags in rows if i is not None and tag in (tags or [])]


def _annotated(annotation_ids: Sequence[int] | None) -> ColumnElement[bool]:
    """Scenario rows an annotation covers (only the ``annotation_ids`` when given)."""
    direct = select(Annotation.scenario_id).where(col(Annotation.scenario_id).is_not(None))
    ranged_a = aliased(Annotation)
    ranged = select(ranged_a.id).where(
        ranged_a.bag_id == Scenario.bag_id,
        col(ranged_a.t_start_s) <= Scenario.t_s,
        col(ranged_a.t_end_s) >= Scenario.t_s,
    )
    if annotation_ids is not None:
        direct = direct.where(col(Annotation.id).in_(annotation_ids))
        ranged = ranged.where(col(ranged_a.id).in_(annotation_ids))
    return or_(col(Scenario.id).in_(direct), ranged.exists())


def _ids_only(_score: Any, _vs: Any) -> list[Any]:
    return [col(Scenario.id)]


def _filtered(
    session: Session,
    f: QueueFilter,
    r: _Resolved,
    columns: Callable[[Any, Any], list[Any]] = _ids_only,
) -> tuple[Any, Any]:
    """The queue's scenarios as ``select(*columns(score, vs))``, where ``score`` and ``vs``
    are the joined score rows (None where not joined), and ``score`` for ordering."""
    from server.settings import get_settings

    settings = get_settings()
    score = aliased(Score, name="score") if r.config_id is not None else None
    vs = aliased(Score, name="vs_score") if r.vs_config_id is not None else None
    q = (
        select(*columns(score, vs))
        .select_from(Scenario)
        .join(Bag, col(Scenario.bag_id) == col(Bag.id))
        .join(Dataset, col(Bag.dataset_id) == col(Dataset.id))
    )
    if f.dataset is not None:
        q = q.where(Bag.dataset_id == find_dataset(session, f.dataset).id)
    if f.bag_id is not None:
        q = q.where(Scenario.bag_id == f.bag_id)
    if f.robot is not None:
        q = q.where(Bag.robot == f.robot)
    if f.label is not None:
        q = q.where(
            col(Scenario.id).in_(
                select(ScenarioLabel.scenario_id).where(ScenarioLabel.label == f.label)
            )
        )
    if f.annotated is not None:
        covered = _annotated(None)
        q = q.where(covered if f.annotated else ~covered)
    if f.annotation_tag is not None:
        q = q.where(_annotated(_tagged_annotation_ids(session, f.annotation_tag)))
    if r.empty:
        q = q.where(false())
    if score is not None:
        q = _join_score(q, score, r.config_id, f.hausdorff_min, f.hausdorff_max)
        if f.outcome == "compliant":
            q = q.where(score.hausdorff <= settings.eps_m)
        elif f.outcome == "not_compliant":
            q = q.where(score.hausdorff > settings.eps_m)
        elif f.outcome == "deviation":
            q = q.where(score.hausdorff > settings.deviation_m)
    if vs is not None:
        q = _join_score(q, vs, r.vs_config_id, f.vs_hausdorff_min, f.vs_hausdorff_max)
    return q, score


def _join_score(
    q: Any, score: Any, config_id: int | None, h_min: float | None, h_max: float | None
) -> Any:
    """``q`` joined to ``score`` (an aliased Score) of one planner config, Hausdorff bounded."""
    q = q.join(
        score,
        and_(
            col(score.scenario_id) == col(Scenario.id),
            col(score.planner_config_id) == config_id,
        ),
    )
    if h_min is not None:
        q = q.where(score.hausdorff >= h_min)
    if h_max is not None:
        q = q.where(score.hausdorff <= h_max)
    return q


def _annotations_of(
    session: Session, scenarios: Sequence[tuple[int, int, float]]
) -> dict[int, list[list[str]]]:
    """The tags of each annotation covering each of ``scenarios`` ((id, bag_id, t_s) each).

    Only the columns needed, and of the range annotations only those overlapping the page's
    times: a bag's whole set as ORM objects made this the queue's costliest step."""
    out: dict[int, list[list[str]]] = {sid: [] for sid, _, _ in scenarios}
    if not scenarios:
        return out
    ids = [sid for sid, _, _ in scenarios]
    for sid, tags in session.exec(
        select(Annotation.scenario_id, Annotation.tags).where(col(Annotation.scenario_id).in_(ids))
    ):
        assert sid is not None
        out[sid].append(list(tags or ()))
    bag_ids = sorted({b for _, b, _ in scenarios})
    t_lo, t_hi = min(t for _, _, t in scenarios), max(t for _, _, t in scenarios)
    ranged = session.exec(
        select(Annotation.bag_id, Annotation.t_start_s, Annotation.t_end_s, Annotation.tags).where(
            col(Annotation.bag_id).in_(bag_ids),
            col(Annotation.t_start_s) <= t_hi,
            col(Annotation.t_end_s) >= t_lo,
        )
    ).all()
    for sid, bag_id, t in scenarios:
        for a_bag, t_start, t_end, tags in ranged:
            if (
                a_bag == bag_id
                and t_start is not None
                and t_end is not None
                and t_start <= t <= t_end
            ):
                out[sid].append(list(tags or ()))
    return out


def _items(session: Session, rows: Sequence[Any], with_scores: bool, with_vs: bool) -> list[dict]:
    from server.settings import get_settings

    settings = get_settings()
    covering = _annotations_of(session, [(r.id, r.bag_id, r.t_s) for r in rows])
    items = []
    for r in rows:
        notes = covering[r.id]
        tags = sorted({t for note_tags in notes for t in note_tags})
        h = r.hausdorff if with_scores else None
        item: dict[str, Any] = {
            "id": r.id,
            "bag_id": r.bag_id,
            "bag": r.file_name,
            "dataset": r.dataset,
            "robot": r.robot,
            "t": r.t_s,
            "labels": list(r.labels),
            "synthetic": r.synthetic,
            "hausdorff": finite(h) if with_scores else None,
            "status": r.status if with_scores else None,
            "compliant": (h <= settings.eps_m) if h is not None else None,
            "vs_hausdorff": finite(r.vs_hausdorff) if with_vs else None,
            "n_annotations": len(notes),
            "annotation_tags": tags,
        }
        items.append(item)
    return items


def _columns(score: Any, vs: Any) -> list[Any]:
    cols: list[Any] = [
        col(Scenario.id).label("id"),
        col(Scenario.bag_id).label("bag_id"),
        col(Scenario.t_s).label("t_s"),
        col(Scenario.labels).label("labels"),
        col(Bag.file_name).label("file_name"),
        col(Bag.robot).label("robot"),
        col(Bag.synthetic).label("synthetic"),
        col(Dataset.name).label("dataset"),
    ]
    if score is not None:
        cols += [score.hausdorff.label("hausdorff"), score.status.label("status")]
    if vs is not None:
        cols.append(vs.hausdorff.label("vs_hausdorff"))
    return cols


def _context(f: QueueFilter, r: _Resolved) -> dict[str, Any]:
    from server.settings import get_settings

    settings = get_settings()
    return {
        "planner": r.planner,
        "planner_config_id": r.config_id,
        "vs_planner": f.vs_planner,
        "vs_planner_config_id": r.vs_config_id,
        "eps": settings.eps_m,
        "deviation": settings.deviation_m,
    }


def list_queue(
    session: Session, f: QueueFilter, *, sort: Sort | None = None, limit: int = 50, offset: int = 0
) -> dict[str, Any]:
    """One page of the queue and its total. ``sort`` (default ``worst`` with a planner, else
    ``time``): ``worst`` is the planner's Hausdorff descending (failed plans, Hausdorff inf,
    first), ``best`` ascending, ``time`` bag then t; ties by scenario id, so pages are stable."""
    r = _resolve(session, f)
    has_scores = r.config_id is not None
    sort = sort or ("worst" if has_scores else "time")
    if sort in ("worst", "best") and not has_scores:
        raise InvalidInput(
            f"sort={sort} orders by a planner's Hausdorff: add planner=NAME",
            detail=[{"loc": ["query", "sort"], "msg": "needs planner"}],
        )
    probe, _ = _filtered(session, f, r)
    total = session.exec(select(func.count()).select_from(probe.subquery())).one()
    q, score = _filtered(session, f, r, _columns)
    if sort == "worst":
        q = q.order_by(score.hausdorff.desc(), col(Scenario.id))
    elif sort == "best":
        q = q.order_by(score.hausdorff.asc(), col(Scenario.id))
    else:
        q = q.order_by(col(Bag.id), col(Scenario.k), col(Scenario.id))
    rows = session.exec(q.offset(offset).limit(limit)).all()
    return {
        "data": _items(session, rows, has_scores, r.vs_config_id is not None),
        "count": int(total),
        "sort": sort,
        **_context(f, r),
    }


def sample_queue(session: Session, f: QueueFilter, *, n: int, seed: int) -> dict[str, Any]:
    """``n`` scenarios drawn at random (seeded: the same filter, data, ``n`` and ``seed`` give
    the same sample, in the same order) from the queue, and how many of them carry each
    annotation tag. Fewer than ``n`` when the queue is shorter."""
    if not 1 <= n <= MAX_SAMPLE:
        raise InvalidInput(f"n must be between 1 and {MAX_SAMPLE} (got {n})")
    r = _resolve(session, f)
    probe, _ = _filtered(session, f, r)
    # Drawn from the ids in id order, so the sample depends on the data, not on the plan.
    population = [int(i) for i in session.exec(probe.order_by(col(Scenario.id))).all()]
    chosen = random.Random(seed).sample(population, min(n, len(population)))
    q, _ = _filtered(session, f, r, _columns)
    by_id = {row.id: row for row in session.exec(q.where(col(Scenario.id).in_(chosen))).all()}
    items = _items(
        session,
        [by_id[i] for i in chosen],
        r.config_id is not None,
        r.vs_config_id is not None,
    )
    tally: Counter[str] = Counter()
    for item in items:
        tally.update(item["annotation_tags"] or [NOT_ANNOTATED])
    return {
        "data": items,
        "n": len(items),
        "population": len(population),
        "seed": seed,
        "n_annotated": sum(1 for i in items if i["n_annotations"]),
        "tally": [
            {"tag": tag, "n": k, "pct": 100.0 * k / len(items)}
            for tag, k in sorted(tally.items(), key=lambda kv: (-kv[1], kv[0]))
        ],
        "synthetic": any(i["synthetic"] for i in items),
        **_context(f, r),
    }


def tally_csv(sample: dict[str, Any]) -> str:
    """A sample's tag tally as CSV: one row per tag (and one for scenarios without any)."""
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    w.writerow(TALLY_COLUMNS)
    for row in sample["tally"]:
        w.writerow(
            [
                row["tag"],
                row["n"],
                f"{row['pct']:.1f}",
                sample["n"],
                sample["population"],
                sample["seed"],
                sample["planner"] or "",
                sample["synthetic"],
            ]
        )
    return buf.getvalue()
