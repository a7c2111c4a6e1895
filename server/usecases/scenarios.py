"""Scenarios: list and filter them, describe one, load one for planning.

One serialisation for the CLI's ``sidewalk scenarios --json`` contract and the API's
``/scenarios`` items: id, bag_id, bag (file name), dataset, robot, t (s since the bag's first
odometry message), pose_odom [x, y, yaw], goal_odom [x, y], goal_robot [x, y], has_lidar,
labels, synthetic; plus demo_robot [[x, y], ...] (robot frame at t) where asked for.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np
from sqlalchemy.engine import Engine
from sqlmodel import Session, col, func, select

from server.data.scenarios import Scenario as LoadedScenario
from server.db.models import Bag, Dataset, PlannerConfig, Scenario, ScenarioLabel, Score
from server.usecases.datasets import find_dataset
from server.usecases.errors import InvalidInput, NotFound
from server.usecases.jsonable import finite


@dataclass(frozen=True)
class ScenarioPage:
    """One page of scenarios and the total count before paging."""

    items: list[dict[str, Any]]
    total: int


def scenario_dict(row: Scenario, bag: Bag, dataset: str) -> dict[str, Any]:
    """A scenario row as the JSON contract (without the demonstration)."""
    return {
        "id": row.id,
        "bag_id": bag.id,
        "bag": bag.file_name,
        "dataset": dataset,
        "robot": bag.robot,
        "t": row.t_s,
        "pose_odom": [row.x_odom, row.y_odom, row.yaw_odom],
        "goal_odom": [row.goal_x_odom, row.goal_y_odom],
        "goal_robot": [row.goal_x_robot, row.goal_y_robot],
        "has_lidar": bag.has_lidar,
        "labels": list(row.labels),
        "synthetic": bag.synthetic,
    }


def newest_config_id(session: Session, planner: str) -> int | None:
    """The newest config of ``planner`` that has scores (None when it has none)."""
    return session.exec(
        select(PlannerConfig.id)
        .where(
            PlannerConfig.planner == planner,
            col(PlannerConfig.id).in_(select(Score.planner_config_id).distinct()),
        )
        .order_by(col(PlannerConfig.created_at).desc(), col(PlannerConfig.id).desc())
    ).first()


def _demo_robot(rows: list[tuple[Scenario, Bag]]) -> list[list[list[float]]]:
    """The demonstrations of ``rows`` (robot frame at t), each bag's arrays opened once."""
    from server.data.bag_arrays import BagArrays
    from server.data.scenarios import build_scenario
    from server.settings import get_settings

    home = get_settings().home
    arrays: dict[int, BagArrays] = {}
    out = []
    for row, bag in rows:
        assert bag.id is not None
        if bag.id not in arrays:
            arrays[bag.id] = BagArrays(home / bag.arrays_dir)
        sc = build_scenario(
            arrays[bag.id],
            row.odom_index,
            row.goal_index,
            history_s=bag.history_s,
            with_scans=False,
        )
        out.append(np.asarray(sc.demo_robot).round(4).tolist())
    return out


def list_scenarios(
    session: Session,
    *,
    dataset: str | None = None,
    bag_id: int | None = None,
    bag: str | None = None,
    label: str | None = None,
    robot: str | None = None,
    planner: str | None = None,
    hausdorff_min: float | None = None,
    hausdorff_max: float | None = None,
    compliant: bool | None = None,
    eps_m: float | None = None,
    limit: int | None = 50,
    offset: int = 0,
    with_demo: bool = False,
) -> ScenarioPage:
    """Scenarios in bag order, filtered and paginated (``limit`` None: all of them).

    ``bag`` is a file name, ``bag_id`` an id. The score filters (``hausdorff_min``,
    ``hausdorff_max``, ``compliant``: Hausdorff <= ``eps_m``, default the settings' ε) use
    ``planner``'s newest scored configuration and need ``planner``; each item then carries
    that ``hausdorff``. ``with_demo`` adds ``demo_robot`` (reads the bags' arrays).
    """
    from server.settings import get_settings

    score_filters = hausdorff_min is not None or hausdorff_max is not None or compliant is not None
    if score_filters and planner is None:
        raise InvalidInput(
            "hausdorff_min, hausdorff_max and compliant filter by a planner's scores: "
            "add planner=NAME",
            detail=[{"loc": ["query", "planner"], "msg": "required with score filters"}],
        )
    eps = get_settings().eps_m if eps_m is None else eps_m
    q = (
        select(Scenario, Bag, Dataset.name)
        .join(Bag, col(Scenario.bag_id) == col(Bag.id))
        .join(Dataset, col(Bag.dataset_id) == col(Dataset.id))
    )
    if dataset is not None:
        q = q.where(Bag.dataset_id == find_dataset(session, dataset).id)
    if bag_id is not None:
        q = q.where(Scenario.bag_id == bag_id)
    if bag is not None:
        q = q.where(Bag.file_name == bag)
    if robot is not None:
        q = q.where(Bag.robot == robot)
    if label is not None:
        q = q.where(
            col(Scenario.id).in_(
                select(ScenarioLabel.scenario_id).where(ScenarioLabel.label == label)
            )
        )
    if planner is not None:
        pc_id = newest_config_id(session, planner)
        if pc_id is None:
            return ScenarioPage([], 0)
        q = q.add_columns(Score.hausdorff).join(
            Score, (Score.scenario_id == Scenario.id) & (Score.planner_config_id == pc_id)
        )
        if hausdorff_min is not None:
            q = q.where(Score.hausdorff >= hausdorff_min)
        if hausdorff_max is not None:
            q = q.where(Score.hausdorff <= hausdorff_max)
        if compliant is True:
            q = q.where(Score.hausdorff <= eps)
        elif compliant is False:
            q = q.where(Score.hausdorff > eps)
    total = session.exec(select(func.count()).select_from(q.subquery())).one()
    q = q.order_by(col(Bag.id), col(Scenario.k)).offset(offset)
    if limit is not None:
        q = q.limit(limit)
    found = session.exec(q).all()
    items = []
    for row in found:
        d = scenario_dict(row[0], row[1], row[2])
        if planner is not None:
            d["hausdorff"] = finite(row[3])
        items.append(d)
    if with_demo:
        for d, demo in zip(items, _demo_robot([(r[0], r[1]) for r in found]), strict=True):
            d["demo_robot"] = demo
    return ScenarioPage(items, int(total))


def load_scenario(engine: Engine, scenario_id: int, *, with_scans: bool = True) -> LoadedScenario:
    """The scenario ready for a planner (its LiDAR window unless ``with_scans`` is False)."""
    from server.data.queries import load_scenario as load

    try:
        return load(engine, scenario_id, with_scans=with_scans)
    except LookupError as exc:
        raise NotFound(
            f"{exc}; `sidewalk scenarios --dataset NAME` lists the scenarios' ids"
        ) from exc


def get_scenario(
    session: Session, engine: Engine, scenario_id: int, *, eps_m: float | None = None
) -> dict[str, Any]:
    """One scenario with its demonstration and every stored score (compliant: <= ``eps_m``)."""
    from server.settings import get_settings

    eps = get_settings().eps_m if eps_m is None else eps_m
    found = session.exec(
        select(Scenario, Bag, Dataset.name)
        .join(Bag, col(Scenario.bag_id) == col(Bag.id))
        .join(Dataset, col(Bag.dataset_id) == col(Dataset.id))
        .where(Scenario.id == scenario_id)
    ).first()
    if found is None:
        raise NotFound(f"no scenario with id {scenario_id}")
    d = scenario_dict(*found)
    sc = load_scenario(engine, scenario_id, with_scans=False)
    d["demo_robot"] = np.asarray(sc.demo_robot).round(4).tolist()
    scores = session.exec(
        select(Score, PlannerConfig)
        .join(PlannerConfig)
        .where(Score.scenario_id == scenario_id)
        .order_by(col(PlannerConfig.planner), col(PlannerConfig.id))
    ).all()
    d["scores"] = [
        {
            "planner": pc.planner,
            "planner_config_id": pc.id,
            "config_hash": pc.config_hash,
            "hausdorff": finite(s.hausdorff),
            "frechet": finite(s.frechet),
            "ade": finite(s.ade),
            "fde": finite(s.fde),
            "compliant": s.hausdorff <= eps,
            "duration_s": s.duration_s,
        }
        for s, pc in scores
    ]
    return d
