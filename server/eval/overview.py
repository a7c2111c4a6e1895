"""The dashboard overview's numbers (compliance table, per-label grid, CDF) from score columns.

The same numbers as :func:`server.eval.results.summary_table` and the report's curves over
:class:`~server.eval.results.ScoreRow` objects, without building one Python object per score:
a dataset's scores are read as three columns (scenario, planner config, Hausdorff) plus one
row per scenario, and each planner config's distances are sorted once and summarised per
label by boolean masks. The summaries go through the same :mod:`server.eval.compliance`
functions, so every figure is bit-identical to the per-row path.
"""

from __future__ import annotations

import json
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray
from sqlalchemy import Text, cast, select
from sqlalchemy.engine import Engine
from sqlmodel import col

from server.db.models import Bag, PlannerConfig, Scenario, Score
from server.db.query import select_columns
from server.eval.compliance import (
    ComplianceSummary,
    cdf,
    check_distances,
    summarise_sorted,
)


@dataclass(frozen=True)
class LabelGroup:
    """The labels shared by a set of scenarios: the bag's tags and the situations at t."""

    tags: tuple[str, ...]
    situations: tuple[str, ...]  # the scenario's labels that are not one of the bag's tags


@dataclass(frozen=True)
class ScoreColumns:
    """A dataset's scores as columns: entry i is one (scenario, planner config)."""

    planner_config_id: NDArray[np.int64]  # (N,)
    hausdorff_m: NDArray[np.float64]  # (N,) inf for a failed plan
    group: NDArray[np.intp]  # (N,) index into ``groups``
    # (N,) rank of the row's scenario in (bag id, k) order: the per-row path's row order.
    scenario_rank: NDArray[np.int64]
    synthetic: NDArray[np.bool_]  # (N,) the row's bag is synthetic
    groups: tuple[LabelGroup, ...]
    planners: dict[int, str]  # planner config id -> planner name

    def __len__(self) -> int:
        return int(self.hausdorff_m.size)


def load_score_columns(
    engine: Engine, dataset_id: int, planners: Sequence[str] | None = None
) -> ScoreColumns:
    """The scores of dataset ``dataset_id`` (optionally of the named planners only)."""
    in_dataset = select(col(Bag.id)).where(col(Bag.dataset_id) == dataset_id)
    with engine.connect() as conn:
        bags = {
            int(bag_id): (tuple(tags or ()), bool(syn))
            for bag_id, tags, syn in conn.execute(
                select_columns(col(Bag.id), col(Bag.tags), col(Bag.synthetic)).where(
                    col(Bag.dataset_id) == dataset_id
                )
            )
        }
        # Labels as their JSON text: scenarios sharing a text share a group, so each
        # distinct text is decoded once rather than once per scenario.
        scenarios = conn.execute(
            select_columns(col(Scenario.id), col(Scenario.bag_id), cast(col(Scenario.labels), Text))
            .where(col(Scenario.bag_id).in_(in_dataset))
            .order_by(col(Scenario.bag_id), col(Scenario.k))
        ).all()
        pc_filter = None
        if planners is not None:
            pc_filter = select(col(PlannerConfig.id)).where(
                col(PlannerConfig.planner).in_(planners)
            )
        q = select_columns(
            col(Score.scenario_id), col(Score.planner_config_id), col(Score.hausdorff)
        ).where(
            col(Score.scenario_id).in_(
                select(col(Scenario.id)).where(col(Scenario.bag_id).in_(in_dataset))
            )
        )
        if pc_filter is not None:
            q = q.where(col(Score.planner_config_id).in_(pc_filter))
        scores = conn.execute(q).all()
        pc_ids = sorted({int(r[1]) for r in scores})
        names = {
            int(i): str(p)
            for i, p in conn.execute(
                select_columns(col(PlannerConfig.id), col(PlannerConfig.planner)).where(
                    col(PlannerConfig.id).in_(pc_ids)
                )
            )
        }

    n_sc = len(scenarios)
    sc_id = np.fromiter((r[0] for r in scenarios), np.int64, n_sc)
    keys: dict[tuple[int, str], int] = {}
    sc_group = np.fromiter(
        (keys.setdefault((r[1], r[2] or "[]"), len(keys)) for r in scenarios), np.intp, n_sc
    )
    sc_syn = np.fromiter((bags[r[1]][1] for r in scenarios), np.bool_, n_sc)
    groups = []
    for bag_id, text in keys:
        tags = bags[bag_id][0]
        tag_set = set(tags)
        labels = json.loads(text) or ()
        groups.append(LabelGroup(tags, tuple(x for x in labels if x not in tag_set)))

    n = len(scores)
    score_sc = np.fromiter((r[0] for r in scores), np.int64, n)
    by_id = np.argsort(sc_id, kind="stable")
    pos = by_id[np.searchsorted(sc_id[by_id], score_sc)]
    return ScoreColumns(
        planner_config_id=np.fromiter((r[1] for r in scores), np.int64, n),
        hausdorff_m=np.fromiter((r[2] for r in scores), np.float64, n),
        group=sc_group[pos],
        scenario_rank=pos.astype(np.int64),
        synthetic=sc_syn[pos],
        groups=tuple(groups),
        planners=names,
    )


@dataclass(frozen=True)
class PlannerSummary:
    """One planner config's compliance: as :class:`server.eval.results.SummaryTable`, less
    the per-bag split, plus the curve label."""

    label: str  # the planner, with ``#config id`` when it has several configs in the set
    planner: str
    planner_config_id: int
    synthetic: bool
    n: int
    total: ComplianceSummary
    per_tag: dict[str, ComplianceSummary]  # sorted by tag
    per_situation: dict[str, ComplianceSummary]  # sorted by situation
    hausdorff_sorted_m: NDArray[np.float64]  # (n,) ascending


def _label_masks(groups: Sequence[LabelGroup], which: str) -> tuple[list[str], NDArray[np.bool_]]:
    """(sorted label names, (L, n_groups) membership)."""
    names = sorted({x for g in groups for x in getattr(g, which)})
    index = {x: i for i, x in enumerate(names)}
    has = np.zeros((len(names), len(groups)), dtype=np.bool_)
    for j, g in enumerate(groups):
        for x in getattr(g, which):
            has[index[x], j] = True
    return names, has


def _per_label(
    d_sorted: NDArray[np.float64],
    group_sorted: NDArray[np.intp],
    names: list[str],
    has: NDArray[np.bool_],
    eps: float,
    deviation: float,
) -> dict[str, ComplianceSummary]:
    out = {}
    for i, name in enumerate(names):
        mask = has[i][group_sorted]
        if mask.any():  # a label none of these scenarios carries is left out, as breakdown does
            out[name] = summarise_sorted(d_sorted[mask], eps=eps, deviation=deviation)
    return out


def planner_summaries(
    cols: ScoreColumns, *, eps: float, deviation: float, per_label: bool = True
) -> list[PlannerSummary]:
    """Per planner config, in the order the configs first appear in (bag id, k, config id)
    order: n, % <= ``eps``, % > ``deviation``, median, p90, overall and (unless
    ``per_label`` is False: empty) per tag and per situation."""
    d_all = check_distances(cols.hausdorff_m)
    if d_all.size == 0:
        return []
    pcs, inv = np.unique(cols.planner_config_id, return_inverse=True)
    first = np.full(pcs.size, np.iinfo(np.int64).max)
    np.minimum.at(first, inv, cols.scenario_rank)
    order = sorted(range(pcs.size), key=lambda j: (int(first[j]), int(pcs[j])))
    configs_of: dict[str, int] = {}
    for pc in pcs:
        planner = cols.planners[int(pc)]
        configs_of[planner] = configs_of.get(planner, 0) + 1
    # One sort for all: by config, then distance; each config's slice is then ascending.
    by = np.lexsort((d_all, inv))
    d_s, g_s, inv_s, syn_s = d_all[by], cols.group[by], inv[by], cols.synthetic[by]
    bounds = np.searchsorted(inv_s, np.arange(pcs.size + 1))
    groups = cols.groups if per_label else ()
    tag_names, tag_has = _label_masks(groups, "tags")
    sit_names, sit_has = _label_masks(groups, "situations")
    out = []
    for j in order:
        lo, hi = int(bounds[j]), int(bounds[j + 1])
        d, g = d_s[lo:hi], g_s[lo:hi]
        pc = int(pcs[j])
        planner = cols.planners[pc]
        out.append(
            PlannerSummary(
                label=planner if configs_of[planner] == 1 else f"{planner}#{pc}",
                planner=planner,
                planner_config_id=pc,
                synthetic=bool(syn_s[lo:hi].any()),
                n=hi - lo,
                total=summarise_sorted(d, eps=eps, deviation=deviation),
                per_tag=_per_label(d, g, tag_names, tag_has, eps, deviation),
                per_situation=_per_label(d, g, sit_names, sit_has, eps, deviation),
                hausdorff_sorted_m=d,
            )
        )
    return out


def cdf_curves(
    summaries: Sequence[PlannerSummary], thresholds_m: NDArray[np.float64]
) -> list[NDArray[np.float64]]:
    """Per planner summary: % of its scenarios with Hausdorff <= each threshold."""
    return [cdf(s.hausdorff_sorted_m, thresholds_m) for s in summaries]
