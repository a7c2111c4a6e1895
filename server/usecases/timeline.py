"""A bag's timeline for the review dashboard: every scenario of one bag in time order, where
the robot was (odom), and each scored planner configuration's Hausdorff at it.

One call per bag replaces one queue request per planner: the timeline page colours the bag's
whole path by a planner's Hausdorff and draws every planner's strip chart from the same rows.
Columns, not rows of objects: a bag of a SCAND length holds about a thousand scenarios, and
the page indexes the columns by scenario position.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from sqlmodel import Session, col, select

from server.db.models import Bag, Dataset, PlannerConfig, Scenario, Score
from server.usecases.errors import NotFound


@dataclass(frozen=True)
class TimelinePlanner:
    """One planner configuration scored on the bag; lists align with the bag's scenarios."""

    planner: str
    planner_config_id: int
    label: str  # the planner's name, "#<config id>" added when the bag has several of it
    hausdorff_m: list[float | None]  # None: not scored there, or failed (infinite)
    status: list[str | None]  # "ok" | "partial" | "failed"; None where not scored


@dataclass(frozen=True)
class BagTimeline:
    bag_id: int
    file_name: str
    dataset: str
    robot: str
    synthetic: bool
    duration_s: float  # s
    eps_m: float  # compliance threshold ε (m)
    deviation_m: float  # "deviates" threshold (m)
    scenario_ids: list[int]  # in time order
    t_s: list[float]  # s since the bag's first odometry stamp
    x_odom_m: list[float]  # robot pose at each scenario's t, odom frame
    y_odom_m: list[float]
    yaw_odom_rad: list[float]
    planners: list[TimelinePlanner]


def bag_timeline(session: Session, bag_id: int, *, eps_m: float, deviation_m: float) -> BagTimeline:
    """The timeline of bag ``bag_id`` (NotFound when there is no such bag)."""
    found = session.exec(
        select(Bag, Dataset.name)
        .join(Dataset, col(Bag.dataset_id) == col(Dataset.id))
        .where(Bag.id == bag_id)
    ).first()
    if found is None:
        raise NotFound(f"no bag with id {bag_id}")
    bag, dataset = found
    rows = session.exec(
        select(Scenario)
        .where(Scenario.bag_id == bag_id)
        .order_by(col(Scenario.t_s), col(Scenario.id))
    ).all()
    position = {r.id: i for i, r in enumerate(rows)}
    scores = session.exec(
        select(Score, col(PlannerConfig.planner))
        .join(PlannerConfig, col(Score.planner_config_id) == col(PlannerConfig.id))
        .join(Scenario, col(Score.scenario_id) == col(Scenario.id))
        .where(Scenario.bag_id == bag_id)
    ).all()
    n = len(rows)
    columns: dict[int, tuple[str, list[float | None], list[str | None]]] = {}
    for score, planner in scores:
        config_id = score.planner_config_id
        if config_id not in columns:
            columns[config_id] = (planner, [None] * n, [None] * n)
        i = position[score.scenario_id]
        columns[config_id][1][i] = score.hausdorff if math.isfinite(score.hausdorff) else None
        columns[config_id][2][i] = score.status
    per_planner: dict[str, int] = {}
    for planner, _h, _s in columns.values():
        per_planner[planner] = per_planner.get(planner, 0) + 1
    planners = [
        TimelinePlanner(
            planner=planner,
            planner_config_id=config_id,
            label=planner if per_planner[planner] == 1 else f"{planner}#{config_id}",
            hausdorff_m=h,
            status=s,
        )
        for config_id, (planner, h, s) in sorted(columns.items(), key=lambda kv: (kv[1][0], kv[0]))
    ]
    assert bag.id is not None
    return BagTimeline(
        bag_id=bag.id,
        file_name=bag.file_name,
        dataset=dataset,
        robot=bag.robot,
        synthetic=bag.synthetic,
        duration_s=bag.duration_s,
        eps_m=eps_m,
        deviation_m=deviation_m,
        scenario_ids=[int(r.id or 0) for r in rows],
        t_s=[r.t_s for r in rows],
        x_odom_m=[r.x_odom for r in rows],
        y_odom_m=[r.y_odom for r in rows],
        yaw_odom_rad=[r.yaw_odom for r in rows],
        planners=planners,
    )
