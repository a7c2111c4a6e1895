"""Reading stored scores back: per-scenario tables and the summary the CLI prints."""

from __future__ import annotations

from dataclasses import dataclass

from sqlalchemy.engine import Engine
from sqlmodel import Session, col

from server.db.models import Bag, Dataset, PlannerConfig, Scenario, Score
from server.db.query import select_columns
from server.eval.compliance import (
    DEFAULT_DEVIATION_M,
    DEFAULT_EPS_M,
    ComplianceSummary,
    breakdown,
    summarise,
)


@dataclass(frozen=True)
class ScoreRow:
    """One stored score with what it needs for grouping."""

    scenario_id: int
    bag: str
    bag_id: int
    synthetic: bool
    t_s: float
    tags: tuple[str, ...]  # SCAND-style, per bag
    situations: tuple[str, ...]  # time-range labels covering the demonstration
    planner: str
    planner_config_id: int
    hausdorff: float
    frechet: float | None
    ade: float | None
    fde: float | None
    duration_s: float


def load_scores(
    engine: Engine, dataset: str, planner_config_ids: list[int] | None = None
) -> list[ScoreRow]:
    """All scores of a dataset (optionally only some planner configs), in scenario order."""
    with Session(engine) as session:
        q = (
            select_columns(
                Score,
                Scenario.t_s,
                Scenario.labels,
                Bag.file_name,
                Bag.synthetic,
                Bag.tags,
                PlannerConfig.planner,
                Bag.id,
            )
            .join(Scenario, col(Score.scenario_id) == Scenario.id)
            .join(Bag, col(Scenario.bag_id) == Bag.id)
            .join(Dataset, col(Bag.dataset_id) == Dataset.id)
            .join(PlannerConfig, col(Score.planner_config_id) == PlannerConfig.id)
            .where(Dataset.name == dataset)
            .order_by(col(Bag.id), col(Scenario.k), col(Score.planner_config_id))
        )
        if planner_config_ids is not None:
            q = q.where(col(Score.planner_config_id).in_(planner_config_ids))
        out = []
        for sc, t_s, labels, bag, syn, tags, planner, bag_id in session.exec(q).all():
            tag_set = set(tags or ())
            out.append(
                ScoreRow(
                    scenario_id=sc.scenario_id,
                    bag=bag,
                    bag_id=bag_id,
                    synthetic=bool(syn),
                    t_s=t_s,
                    tags=tuple(tags or ()),
                    situations=tuple(x for x in labels or () if x not in tag_set),
                    planner=planner,
                    planner_config_id=sc.planner_config_id,
                    hausdorff=sc.hausdorff,
                    frechet=sc.frechet,
                    ade=sc.ade,
                    fde=sc.fde,
                    duration_s=sc.duration_s,
                )
            )
        return out


@dataclass(frozen=True)
class SummaryTable:
    """Per-bag and per-label compliance of one planner config."""

    planner: str
    planner_config_id: int
    synthetic: bool
    per_bag: dict[str, ComplianceSummary]
    per_tag: dict[str, ComplianceSummary]
    per_situation: dict[str, ComplianceSummary]
    total: ComplianceSummary


def summary_table(
    rows: list[ScoreRow],
    planner_config_id: int,
    *,
    eps: float = DEFAULT_EPS_M,
    deviation: float = DEFAULT_DEVIATION_M,
) -> SummaryTable:
    """Group one planner config's scores by bag and by label."""
    mine = [r for r in rows if r.planner_config_id == planner_config_id]
    bags: dict[str, list[float]] = {}
    for r in mine:
        bags.setdefault(r.bag, []).append(r.hausdorff)
    per_bag = {b: summarise(v, eps=eps, deviation=deviation) for b, v in bags.items()}
    per_tag = breakdown(
        [r.hausdorff for r in mine], [r.tags for r in mine], eps=eps, deviation=deviation
    )
    per_situation = breakdown(
        [r.hausdorff for r in mine], [r.situations for r in mine], eps=eps, deviation=deviation
    )
    planner = mine[0].planner if mine else "?"
    return SummaryTable(
        planner,
        planner_config_id,
        any(r.synthetic for r in mine),
        per_bag,
        per_tag,
        per_situation,
        summarise([r.hausdorff for r in mine], eps=eps, deviation=deviation),
    )
