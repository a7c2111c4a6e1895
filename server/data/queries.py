"""Read scenarios back from the database and the array store."""

from __future__ import annotations

from typing import Any

from sqlalchemy.engine import Engine
from sqlmodel import Session, col, select

from server.data.bag_arrays import BagArrays
from server.data.scenarios import Scenario, build_scenario
from server.db.models import Bag, Dataset, ScenarioLabel
from server.db.models import Scenario as ScenarioRow
from server.settings import get_settings


def dataset_id(session: Session, dataset: str) -> int:
    """The id of ``dataset``; the error lists the known datasets."""
    ds = session.exec(select(Dataset).where(Dataset.name == dataset)).first()
    if ds is None or ds.id is None:
        names = ", ".join(session.exec(select(Dataset.name).order_by(Dataset.name)).all()) or "none"
        msg = f"no dataset named '{dataset}' (datasets: {names}); run `sidewalk ingest` first"
        raise LookupError(msg)
    return ds.id


def list_scenarios(
    engine: Engine,
    dataset: str,
    *,
    bag: str | None = None,
    label: str | None = None,
    limit: int | None = None,
) -> list[dict[str, Any]]:
    """The CLI's JSON contract: one dict per scenario (see ``sidewalk scenarios --help``)."""
    home = get_settings().home
    with Session(engine) as session:
        ds_id = dataset_id(session, dataset)
        q = (
            select(ScenarioRow, Bag)
            .join(Bag)
            .where(Bag.dataset_id == ds_id)
            .order_by(Bag.id, ScenarioRow.k)
        )
        if bag is not None:
            q = q.where(Bag.file_name == bag)
        if label is not None:
            q = q.where(
                col(ScenarioRow.id).in_(
                    select(ScenarioLabel.scenario_id).where(ScenarioLabel.label == label)
                )
            )
        if limit is not None:
            q = q.limit(limit)
        pairs = session.exec(q).all()
    arrays: dict[int, BagArrays] = {}
    items = []
    for row, b in pairs:
        assert b.id is not None
        if b.id not in arrays:
            arrays[b.id] = BagArrays(home / b.arrays_dir)
        sc = build_scenario(
            arrays[b.id], row.odom_index, row.goal_index, history_s=b.history_s, with_scans=False
        )
        items.append(
            {
                "id": row.id,
                "bag": b.file_name,
                "bag_id": b.id,
                "robot": b.robot,
                "t": row.t_s,
                "pose_odom": [row.x_odom, row.y_odom, row.yaw_odom],
                "goal_odom": [row.goal_x_odom, row.goal_y_odom],
                "goal_robot": [row.goal_x_robot, row.goal_y_robot],
                "demo_robot": sc.demo_robot.round(4).tolist(),
                "has_lidar": b.has_lidar,
                "labels": list(row.labels),
                "synthetic": b.synthetic,
            }
        )
    return items


def load_scenario(engine: Engine, scenario_id: int, *, with_scans: bool = True) -> Scenario:
    """One scenario by id, with its LiDAR window unless ``with_scans`` is False."""
    with Session(engine) as session:
        row = session.get(ScenarioRow, scenario_id)
        if row is None:
            msg = f"no scenario with id {scenario_id}"
            raise LookupError(msg)
        b = session.get(Bag, row.bag_id)
        assert b is not None
    arrays = BagArrays(get_settings().home / b.arrays_dir)
    return build_scenario(
        arrays,
        row.odom_index,
        row.goal_index,
        history_s=b.history_s,
        scenario_id=row.id,
        bag_id=b.id,
        labels=tuple(row.labels),
        with_scans=with_scans,
    )
