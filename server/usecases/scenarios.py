"""Scenarios: list and filter them, describe one, load one for planning.

One serialisation for the CLI's ``sidewalk scenarios --json`` contract and the API's
``/scenarios`` items: id, bag_id, bag (file name), dataset, robot, t (s since the bag's first
odometry message), pose_odom [x, y, yaw], goal_odom [x, y], goal_robot [x, y], has_lidar,
labels, synthetic; plus demo_robot [[x, y], ...] (robot frame at t) where asked for.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from functools import lru_cache
from typing import Any

import numpy as np
from sqlalchemy import Integer, bindparam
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


# The columns of one list item, in scenario_dict's order (the first is the filter query's).
_ITEM_COLUMNS = (
    col(Scenario.id),
    col(Scenario.bag_id),
    col(Bag.file_name),
    col(Dataset.name),
    col(Bag.robot),
    col(Scenario.t_s),
    col(Scenario.x_odom),
    col(Scenario.y_odom),
    col(Scenario.yaw_odom),
    col(Scenario.goal_x_odom),
    col(Scenario.goal_y_odom),
    col(Scenario.goal_x_robot),
    col(Scenario.goal_y_robot),
    col(Bag.has_lidar),
    col(Scenario.labels),
    col(Bag.synthetic),
)


# The statements of the list, built once per combination of filters with their values as
# bound parameters: building a select and, for a new statement object, matching its columns
# to the cached compiled form cost more than running it (the list is the dashboard's busiest
# request, bench/bench_api_load.py).
_DATASET_ID = select(col(Dataset.id)).where(col(Dataset.name) == bindparam("dataset"))


@dataclass(frozen=True)
class _Filters:
    """Which filters a list request uses (their values are the statements' parameters)."""

    dataset: bool
    bag_id: bool
    bag: bool
    robot: bool
    label: bool
    planner: bool
    hausdorff_min: bool
    hausdorff_max: bool
    compliant: bool | None
    limit: bool


@lru_cache(maxsize=256)
def _list_statements(f: _Filters) -> tuple[Any, Any]:
    """(count, page) statements for the filters ``f``."""
    q: Any = (
        select(col(Scenario.id))
        .join(Bag, col(Scenario.bag_id) == col(Bag.id))
        .join(Dataset, col(Bag.dataset_id) == col(Dataset.id))
    )
    if f.dataset:  # by name: no lookup first (an unknown name is told apart when empty)
        q = q.where(col(Dataset.name) == bindparam("dataset"))
    if f.bag_id:
        q = q.where(col(Scenario.bag_id) == bindparam("bag_id"))
    if f.bag:
        q = q.where(col(Bag.file_name) == bindparam("bag"))
    if f.robot:
        q = q.where(col(Bag.robot) == bindparam("robot"))
    if f.label:
        q = q.where(
            col(Scenario.id).in_(
                select(col(ScenarioLabel.scenario_id)).where(
                    col(ScenarioLabel.label) == bindparam("label")
                )
            )
        )
    columns: list[Any] = list(_ITEM_COLUMNS[1:])
    if f.planner:
        q = q.join(
            Score,
            (col(Score.scenario_id) == col(Scenario.id))
            & (col(Score.planner_config_id) == bindparam("pc_id")),
        )
        if f.hausdorff_min:
            q = q.where(col(Score.hausdorff) >= bindparam("hausdorff_min"))
        if f.hausdorff_max:
            q = q.where(col(Score.hausdorff) <= bindparam("hausdorff_max"))
        if f.compliant is True:
            q = q.where(col(Score.hausdorff) <= bindparam("eps"))
        elif f.compliant is False:
            q = q.where(col(Score.hausdorff) > bindparam("eps"))
        columns.append(col(Score.hausdorff))
    count = select(func.count()).select_from(q.subquery())
    page = (
        q.add_columns(*columns)
        .order_by(col(Bag.id), col(Scenario.k))
        .offset(bindparam("offset", type_=Integer))
    )
    if f.limit:
        page = page.limit(bindparam("limit", type_=Integer))
    return count, page


def _dataset_id(session: Session, dataset: str) -> int:
    """The id of ``dataset`` in one query; ``NotFound`` (listing the known ones) if none."""
    found = session.connection().execute(_DATASET_ID, {"dataset": dataset}).scalar_one_or_none()
    if found is None:
        found = find_dataset(session, dataset).id  # raises NotFound naming the datasets
    assert found is not None
    return found


_NEWEST_CONFIG = (
    select(col(PlannerConfig.id))
    .where(
        col(PlannerConfig.planner) == bindparam("planner"),
        col(PlannerConfig.id).in_(select(col(Score.planner_config_id)).distinct()),
    )
    .order_by(col(PlannerConfig.created_at).desc(), col(PlannerConfig.id).desc())
    .limit(1)
)


def newest_config_id(session: Session, planner: str) -> int | None:
    """The newest config of ``planner`` that has scores (None when it has none)."""
    return session.connection().execute(_NEWEST_CONFIG, {"planner": planner}).scalar_one_or_none()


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
    # The page is read as plain columns (no ORM objects, no bag JSON columns decoded per
    # row); the filters go into a lean id query that the count reuses.
    params: dict[str, Any] = {"offset": offset, "limit": limit, "dataset": dataset}
    if planner is not None:
        pc_id = newest_config_id(session, planner)
        if pc_id is None:
            if dataset is not None:
                _dataset_id(session, dataset)  # an unknown dataset is still a NotFound
            return ScenarioPage([], 0)
        params.update(
            pc_id=pc_id, hausdorff_min=hausdorff_min, hausdorff_max=hausdorff_max, eps=eps
        )
    params.update(bag_id=bag_id, bag=bag, robot=robot, label=label)
    count, page = _list_statements(
        _Filters(
            dataset=dataset is not None,
            bag_id=bag_id is not None,
            bag=bag is not None,
            robot=robot is not None,
            label=label is not None,
            planner=planner is not None,
            hausdorff_min=hausdorff_min is not None,
            hausdorff_max=hausdorff_max is not None,
            compliant=compliant,
            limit=limit is not None,
        )
    )
    conn = session.connection()
    total = conn.execute(count, params).scalar_one()
    if total == 0 and dataset is not None:
        _dataset_id(session, dataset)  # NotFound for an unknown dataset, not an empty page
    rows: Sequence[Any] = conn.execute(page, params).all()  # a row per item, 16 or 17 columns
    items = []
    for r in rows:
        d = {
            "id": r[0],
            "bag_id": r[1],
            "bag": r[2],
            "dataset": r[3],
            "robot": r[4],
            "t": r[5],
            "pose_odom": [r[6], r[7], r[8]],
            "goal_odom": [r[9], r[10]],
            "goal_robot": [r[11], r[12]],
            "has_lidar": r[13],
            "labels": list(r[14]),
            "synthetic": r[15],
        }
        if planner is not None:
            d["hausdorff"] = finite(r[16])
        items.append(d)
    if with_demo:
        ids = [d["id"] for d in items]
        found = {
            sc.id: (sc, b)
            for sc, b in session.exec(
                select(Scenario, Bag)
                .join(Bag, col(Scenario.bag_id) == col(Bag.id))
                .where(col(Scenario.id).in_(ids))
            ).all()
        }
        for d, demo in zip(items, _demo_robot([found[i] for i in ids]), strict=True):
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
