"""Datasets and their bags: list, look up, describe."""

from __future__ import annotations

from typing import Any

from sqlmodel import Session, col, func, select

from server.db.models import Bag, BagLabel, Dataset, Scenario
from server.usecases.errors import NotFound


def find_dataset(session: Session, name: str) -> Dataset:
    """The dataset called ``name``; ``NotFound`` lists the known ones."""
    from server.data.queries import dataset_id

    try:
        ds = session.get(Dataset, dataset_id(session, name))
    except LookupError as exc:
        raise NotFound(str(exc)) from exc
    assert ds is not None
    return ds


def _dataset_dict(session: Session, ds: Dataset) -> dict[str, Any]:
    n_bags = session.exec(select(func.count(col(Bag.id))).where(Bag.dataset_id == ds.id)).one()
    n_syn = session.exec(
        select(func.count(col(Bag.id))).where(Bag.dataset_id == ds.id, col(Bag.synthetic))
    ).one()
    n_sc = session.exec(
        select(func.count(col(Scenario.id))).join(Bag).where(Bag.dataset_id == ds.id)
    ).one()
    return {
        "id": ds.id,
        "name": ds.name,
        "n_bags": n_bags,
        "n_scenarios": n_sc,
        "synthetic": bool(n_syn),
        "created_at": ds.created_at,
    }


def list_datasets(session: Session) -> list[dict[str, Any]]:
    """Every dataset with its number of bags and scenarios."""
    rows = session.exec(select(Dataset).order_by(col(Dataset.id))).all()
    return [_dataset_dict(session, ds) for ds in rows]


def get_dataset(session: Session, dataset_id: int) -> dict[str, Any]:
    """One dataset by id."""
    ds = session.get(Dataset, dataset_id)
    if ds is None:
        raise NotFound(f"no dataset with id {dataset_id}")
    return _dataset_dict(session, ds)


def _bag_dict(session: Session, bag: Bag, dataset: str) -> dict[str, Any]:
    n_sc = session.exec(select(func.count(col(Scenario.id))).where(Scenario.bag_id == bag.id)).one()
    labels = session.exec(
        select(BagLabel).where(BagLabel.bag_id == bag.id).order_by(col(BagLabel.t_start_s))
    ).all()
    return {
        "id": bag.id,
        "dataset_id": bag.dataset_id,
        "dataset": dataset,
        "file_name": bag.file_name,
        "robot": bag.robot,
        "has_lidar": bag.has_lidar,
        "synthetic": bag.synthetic,
        "duration_s": bag.duration_s,
        "tags": list(bag.tags),
        "warnings": list(bag.warnings),
        "n_scenarios": n_sc,
        "situations": [
            {"label": b.label, "t_start_s": b.t_start_s, "t_end_s": b.t_end_s} for b in labels
        ],
    }


def list_bags(session: Session, dataset: str | None = None) -> list[dict[str, Any]]:
    """Ingested bags, optionally of one dataset (``NotFound`` for an unknown one)."""
    q = select(Bag, Dataset.name).join(Dataset).order_by(col(Bag.id))
    if dataset is not None:
        q = q.where(Bag.dataset_id == find_dataset(session, dataset).id)
    return [_bag_dict(session, b, name) for b, name in session.exec(q).all()]


def get_bag(session: Session, bag_id: int) -> dict[str, Any]:
    """One bag by id: robot, LiDAR, duration, tags, ingest warnings, situations."""
    bag = session.get(Bag, bag_id)
    if bag is None:
        raise NotFound(f"no bag with id {bag_id}")
    ds = session.get(Dataset, bag.dataset_id)
    assert ds is not None
    return _bag_dict(session, bag, ds.name)
