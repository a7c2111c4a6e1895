"""Train/val/test splits of a dataset by BAG, stored once and reused.

Scenarios 0.5 s apart in one bag share most of their LiDAR history, so splitting by
scenario would leak near-copies of test samples into training. A split is therefore a
partition of the dataset's bags, drawn from a seeded permutation of the sorted bag ids and
stored in the ``LearningSplit`` table so that every later run sees the same bags.
Out-of-distribution testing uses another dataset altogether (e.g. the ``lab`` family).
"""

from __future__ import annotations

import numpy as np
from sqlalchemy.engine import Engine
from sqlalchemy.exc import IntegrityError
from sqlmodel import Session, select

from server.data.queries import dataset_id
from server.db.models import Bag, LearningSplit

PARTS = ("train", "val", "test")


class SplitError(ValueError):
    """A split cannot be made or does not match the request (the message says why)."""


def partition_bags(
    bag_ids: list[int], seed: int, fractions: tuple[float, float, float]
) -> dict[str, list[int]]:
    """Split bag ids into train/val/test; every part gets at least one bag."""
    if len(fractions) != 3 or any(f < 0 for f in fractions) or sum(fractions) <= 0:
        raise SplitError(f"fractions must be three non-negative numbers, got {fractions}")
    n = len(bag_ids)
    if n < 3:
        msg = f"a by-bag split needs at least 3 bags (train, val, test); this dataset has {n}"
        raise SplitError(msg)
    total = float(sum(fractions))
    n_val = max(1, round(n * fractions[1] / total))
    n_test = max(1, round(n * fractions[2] / total))
    while n - n_val - n_test < 1:  # keep a training bag; shrink the larger held-out part
        if n_val >= n_test:
            n_val -= 1
        else:
            n_test -= 1
    order = np.random.default_rng(seed).permutation(np.asarray(sorted(bag_ids), dtype=np.int64))
    ids = [int(b) for b in order]
    return {
        "train": sorted(ids[: n - n_val - n_test]),
        "val": sorted(ids[n - n_val - n_test : n - n_test]),
        "test": sorted(ids[n - n_test :]),
    }


def get_or_create_split(
    engine: Engine,
    dataset: str,
    *,
    name: str = "default",
    seed: int = 0,
    fractions: tuple[float, float, float] = (0.7, 0.15, 0.15),
) -> LearningSplit:
    """The stored split ``name`` of ``dataset``, created from ``seed`` on first use.

    A stored split is returned as it is (adding bags later does not reshuffle it); asking for
    an existing name with another seed is an error rather than a silent reuse.
    """
    with Session(engine) as session:
        ds_id = dataset_id(session, dataset)
        row = _stored(session, ds_id, name)
        if row is None:
            ids = session.exec(select(Bag.id).where(Bag.dataset_id == ds_id))
            bag_ids = [b for b in ids if b is not None]  # a stored row's key is never None
            try:
                parts = partition_bags(bag_ids, seed, fractions)
            except SplitError as exc:
                raise SplitError(f"dataset '{dataset}': {exc}") from exc
            row = LearningSplit(dataset_id=ds_id, name=name, seed=seed, bags=parts)
            session.add(row)
            try:
                session.commit()
            except IntegrityError:  # another process stored it first: use theirs
                session.rollback()
                row = _stored(session, ds_id, name)
                assert row is not None
            session.refresh(row)
        if row.seed != seed:
            msg = (
                f"split '{name}' of dataset '{dataset}' exists with seed {row.seed}, not {seed}; "
                "use another split name for another seed"
            )
            raise SplitError(msg)
        session.expunge(row)
    return row


def _stored(session: Session, ds_id: int, name: str) -> LearningSplit | None:
    return session.exec(
        select(LearningSplit).where(LearningSplit.dataset_id == ds_id, LearningSplit.name == name)
    ).first()


def part_of_bags(split: LearningSplit) -> dict[int, str]:
    """bag id -> "train" | "val" | "test"."""
    return {int(b): part for part in PARTS for b in split.bags.get(part, [])}
