"""The dashboard overview's data: the compliance table and grid, and the CDF, of a dataset.

The same JSON as :func:`server.usecases.reports.compliance` and
:func:`server.usecases.reports.cdf_series` over :func:`~server.usecases.reports.scores_of`'s
rows, computed from score columns (:mod:`server.eval.overview`) and kept per (engine,
dataset, question) until the scores change.

"Until the scores change" is checked on every call by :func:`scores_fingerprint`, a few
index-only reads. Scores are only ever inserted (``ON CONFLICT DO NOTHING``) or deleted (by
cascade, with their bag, scenario or planner config), and the rows they are grouped by (bag
tags, scenario labels, planner names) are never updated in place, only replaced with the
bag; so any change to a dataset's numbers changes the score count, the newest score id, or
the newest score's insertion time (a new row gets the highest id, and SQLite may reuse the
id of a deleted highest row, so the time is part of it). Writes by another process (a
``sidewalk evaluate`` beside the server) are seen the same way.
"""

from __future__ import annotations

import threading
import weakref
from collections import OrderedDict
from collections.abc import Callable, Sequence
from typing import TYPE_CHECKING, Any

from sqlalchemy import func, select
from sqlalchemy.engine import Engine
from sqlmodel import Session, col

from server.db.models import Bag, Dataset, Score
from server.usecases.errors import NotFound
from server.usecases.jsonable import finite

if TYPE_CHECKING:
    from server.eval.overview import PlannerSummary

CACHE_ENTRIES = 64  # per engine: (dataset, question) pairs kept, least recently used dropped

Fingerprint = tuple[Any, ...]
_lock = threading.Lock()
_caches: weakref.WeakKeyDictionary[Engine, OrderedDict[tuple[Any, ...], tuple[Fingerprint, Any]]]
_caches = weakref.WeakKeyDictionary()

# One scalar subquery each: SQLite answers a lone count(*) from the b-tree's page counts and
# a lone max(id) from the end of the rowid b-tree, but "count(*), max(id)" together scan the
# table (25 ms at 10⁵ scores on a loaded machine, against well under 1 ms).
_FINGERPRINT = (
    select(func.count()).select_from(Score).scalar_subquery(),
    select(func.max(col(Score.id))).scalar_subquery(),
    select(col(Score.created_at)).order_by(col(Score.id).desc()).limit(1).scalar_subquery(),
    select(func.count()).select_from(Bag).scalar_subquery(),
    select(func.max(col(Bag.id))).scalar_subquery(),
)


def scores_fingerprint(engine: Engine) -> Fingerprint:
    """What changes whenever any stored score (or a bag) is inserted or deleted."""
    with engine.connect() as conn:
        return tuple(conn.execute(select(*_FINGERPRINT)).one())


def _lookup(engine: Engine, dataset: str) -> tuple[int, Fingerprint]:
    """(the dataset's id, the scores' fingerprint) in one round trip; ``NotFound`` (naming
    the known datasets) for an unknown name."""
    ds_id = select(col(Dataset.id)).where(col(Dataset.name) == dataset).scalar_subquery()
    with engine.connect() as conn:
        found, *fp = conn.execute(select(ds_id, *_FINGERPRINT)).one()
    if found is None:
        from server.usecases.datasets import find_dataset

        with Session(engine) as session:
            find_dataset(session, dataset)  # raises NotFound with the known names
        raise NotFound(f"no dataset called '{dataset}'")  # created and gone meanwhile
    return int(found), tuple(fp)


def _cached(
    engine: Engine, fp: Fingerprint, key: tuple[Any, ...], compute: Callable[[], Any]
) -> Any:
    # Callers read ``fp`` before the data: a write landing in between makes the entry look
    # older than it is (recomputed next time), never newer.
    with _lock:
        cache = _caches.setdefault(engine, OrderedDict())
        hit = cache.get(key)
        if hit is not None and hit[0] == fp:
            cache.move_to_end(key)
            return hit[1]
    value = compute()
    with _lock:
        cache[key] = (fp, value)
        cache.move_to_end(key)
        while len(cache) > CACHE_ENTRIES:
            cache.popitem(last=False)
    return value


def clear_cache() -> None:
    """Forget every kept answer (they are also dropped when their scores change)."""
    with _lock:
        _caches.clear()


def _no_scores(dataset: str, planners: Sequence[str] | None) -> NotFound:
    which = f" for {', '.join(planners)}" if planners else ""
    return NotFound(
        f"dataset '{dataset}' has no scores yet{which}: run "
        f"`sidewalk evaluate --dataset {dataset}` first"
    )


def _summaries(
    engine: Engine,
    ds_id: int,
    fp: Fingerprint,
    planners: tuple[str, ...] | None,
    eps: float,
    deviation: float,
) -> tuple[bool, list[PlannerSummary]]:
    """(any synthetic, per planner config summaries): loaded once per fingerprint and shared
    by the compliance table and the unfiltered CDF (the overview page asks for both)."""
    from server.eval.overview import load_score_columns, planner_summaries

    def compute() -> tuple[bool, list[PlannerSummary]]:
        cols = load_score_columns(engine, ds_id, planners)
        per_label = planners is None  # the filtered CDF has no table
        summaries = planner_summaries(cols, eps=eps, deviation=deviation, per_label=per_label)
        return bool(cols.synthetic.any()), summaries

    return _cached(engine, fp, ("summaries", ds_id, planners, eps, deviation), compute)


def _summary_dict(s: Any) -> dict[str, Any]:
    from server.usecases.reports import summary_dict

    return summary_dict(s)


def compliance_of(
    engine: Engine,
    dataset: str,
    *,
    eps_m: float | None = None,
    deviation_m: float | None = None,
) -> dict[str, Any]:
    """Per planner config: n, % <= ε, % > deviation, median, p90; per tag and situation
    (the JSON of ``reports.compliance``); ``NotFound`` for an unknown dataset or one
    without scores. The dict is shared between callers: do not modify it."""
    from server.usecases.reports import thresholds

    eps, deviation = thresholds(eps_m, deviation_m)
    ds_id, fp = _lookup(engine, dataset)

    def compute() -> dict[str, Any] | None:
        synthetic, summaries = _summaries(engine, ds_id, fp, None, eps, deviation)
        if not summaries:
            return None
        data = [
            {
                "label": s.label,
                "planner": s.planner,
                "planner_config_id": s.planner_config_id,
                "synthetic": s.synthetic,
                "total": _summary_dict(s.total),
                "per_tag": {k: _summary_dict(v) for k, v in s.per_tag.items()},
                "per_situation": {k: _summary_dict(v) for k, v in s.per_situation.items()},
            }
            for s in summaries
        ]
        return {"dataset": dataset, "synthetic": synthetic, "data": data}

    out = _cached(engine, fp, ("compliance", ds_id, dataset, eps, deviation), compute)
    if out is None:
        raise _no_scores(dataset, None)
    return out


def cdf_of(engine: Engine, dataset: str, planners: Sequence[str] | None = None) -> dict[str, Any]:
    """The paper's curve, % of scenarios with Hausdorff <= each threshold per planner config
    (the JSON of ``reports.cdf_series``), optionally of some planners only; ``NotFound`` for
    an unknown dataset or one without scores for these planners. The dict is shared between
    callers: do not modify it."""
    from server.eval.compliance import default_thresholds
    from server.eval.overview import cdf_curves
    from server.usecases.reports import thresholds

    # The curves need no thresholds; the settings' are those of the shared summaries.
    eps, deviation = thresholds(None, None)
    ds_id, fp = _lookup(engine, dataset)
    wanted = tuple(planners) if planners else None

    def compute() -> dict[str, Any] | None:
        synthetic, summaries = _summaries(engine, ds_id, fp, wanted, eps, deviation)
        if not summaries:
            return None
        grid = default_thresholds(10.0, 0.05)
        return {
            "dataset": dataset,
            "synthetic": synthetic,
            "thresholds": grid.tolist(),
            "series": [
                {
                    "label": s.label,
                    "planner": s.planner,
                    "planner_config_id": s.planner_config_id,
                    "n": s.n,
                    "pct": [finite(v) for v in pct.tolist()],
                }
                for s, pct in zip(summaries, cdf_curves(summaries, grid), strict=True)
            ],
        }

    out = _cached(engine, fp, ("cdf", ds_id, dataset, wanted), compute)
    if out is None:
        raise _no_scores(dataset, planners)
    return out
