"""By-bag splits and the memory-mapped learning cache on real generated data."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from sqlmodel import Session, select

from server.data.queries import load_scenario
from server.db.models import Bag, Dataset, LearningSplit
from server.db.models import Scenario as ScenarioRow
from server.learn.bev import demo_waypoints, scenario_bev, scenario_state
from server.learn.cache import build_cache
from server.learn.splits import SplitError, get_or_create_split, partition_bags
from tests.learn import TINY_BEV
from tests.learn.fixtures import engine, learn_root  # noqa: F401 (pytest fixtures)


def test_partition_is_by_bag_disjoint_complete_and_seeded() -> None:
    ids = list(range(10, 30))
    a = partition_bags(ids, 0, (0.7, 0.15, 0.15))
    parts = [set(a[p]) for p in ("train", "val", "test")]
    assert sum(map(len, parts)) == 20 and set().union(*parts) == set(ids)  # complete
    assert all(not (x & y) for i, x in enumerate(parts) for y in parts[i + 1 :])  # disjoint
    assert [len(p) for p in parts] == [14, 3, 3]
    assert partition_bags(list(reversed(ids)), 0, (0.7, 0.15, 0.15)) == a  # order-free
    assert partition_bags(ids, 1, (0.7, 0.15, 0.15)) != a
    small = partition_bags([1, 2, 3], 4, (0.7, 0.15, 0.15))
    assert [len(small[p]) for p in ("train", "val", "test")] == [1, 1, 1]


def test_split_is_stored_reused_and_never_leaks(engine) -> None:
    split = get_or_create_split(engine, "campus")
    with Session(engine) as s:
        ds = s.exec(select(Dataset).where(Dataset.name == "campus")).one()
        bag_ids = set(s.exec(select(Bag.id).where(Bag.dataset_id == ds.id)).all())
        assert len(s.exec(select(LearningSplit)).all()) == 1
    parts = [set(split.bags[p]) for p in ("train", "val", "test")]
    assert set().union(*parts) == bag_ids and sum(map(len, parts)) == len(bag_ids) == 4
    assert split.bags == {"train": [1, 3], "val": [2], "test": [4]}  # seed 0, sorted ids
    again = get_or_create_split(engine, "campus")
    assert again.id == split.id and again.bags == split.bags
    other = get_or_create_split(engine, "campus", name="s7", seed=7)
    assert other.id != split.id
    with pytest.raises(SplitError, match="exists with seed 7, not 0"):
        get_or_create_split(engine, "campus", name="s7", seed=0)
    with pytest.raises(SplitError, match="needs at least 3 bags.*has 1"):
        get_or_create_split(engine, "lab")
    with pytest.raises(LookupError, match="no dataset named 'nope'"):
        get_or_create_split(engine, "nope")


def test_cache_holds_what_scenarios_give_and_is_reused(engine, home: Path) -> None:
    calls: list[tuple[int, int]] = []
    cache = build_cache(
        engine, home, "campus", TINY_BEV, progress=lambda d, t: calls.append((d, t))
    )
    assert not cache.reused and calls[-1][0] == calls[-1][1] == len(cache)
    assert cache.folder.parent == home / "learn" and cache.folder.name.startswith("campus-")
    assert not list((home / "learn").glob(".tmp-*"))  # written aside, renamed into place
    with Session(engine) as s:
        rows = s.exec(
            select(ScenarioRow.id, ScenarioRow.bag_id)
            .join(Bag)
            .join(Dataset)
            .where(Dataset.name == "campus")
            .order_by(ScenarioRow.bag_id, ScenarioRow.k)
        ).all()
    assert cache.scenario_ids.tolist() == [r[0] for r in rows]
    assert cache.bag_ids.tolist() == [r[1] for r in rows]
    assert cache.bev.shape == (len(rows), *TINY_BEV.shape) and cache.bev.dtype == np.uint8
    assert isinstance(cache.bev, np.memmap)
    for row in (0, len(rows) // 2, len(rows) - 1):
        sc = load_scenario(engine, int(cache.scenario_ids[row]))
        np.testing.assert_array_equal(cache.bev[row], scenario_bev(sc, TINY_BEV))
        np.testing.assert_array_equal(cache.state[row], scenario_state(sc, TINY_BEV))
        np.testing.assert_array_equal(cache.target[row], demo_waypoints(sc.demo_robot, 16))
    assert cache.bev[0, :4].any()  # the generated campus has obstacles in view
    again = build_cache(engine, home, "campus", TINY_BEV)
    assert again.reused and again.folder == cache.folder
    np.testing.assert_array_equal(again.bev, cache.bev)
    # Scenarios removed from the database: the cache no longer matches and is rebuilt.
    with Session(engine) as s:
        for r in s.exec(select(ScenarioRow).where(ScenarioRow.bag_id == 4)).all():
            s.delete(r)
        s.commit()
    rebuilt = build_cache(engine, home, "campus", TINY_BEV)
    assert not rebuilt.reused and 4 not in set(rebuilt.bag_ids.tolist())
    assert len(rebuilt) == len(rows) - sum(1 for r in rows if r[1] == 4)
