"""Read scenarios back from the database and the array store."""

from __future__ import annotations

from sqlalchemy.engine import Engine
from sqlmodel import Session, select

from server.data.bag_arrays import BagArrays
from server.data.scenarios import Scenario, build_scenario
from server.db.models import Bag, Dataset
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
