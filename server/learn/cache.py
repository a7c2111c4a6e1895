"""Learning tensors of a whole dataset, built once per (dataset, BEV config) and memory-mapped.

Layout of ``home/learn/<dataset>-<config hash[:12]>/``::

    meta.json          config, config hash, format, scenario ids, bag ids, build time
    bev.npy            uint8 (N, C, NX, NY)   see server.learn.bev
    state.npy          float32 (N, D)         goal + odometry samples
    target.npy         float32 (N, K, 2)      demonstration waypoints (robot frame, m)
    scenario_ids.npy   int64 (N,)             Scenario.id of each row
    bag_ids.npy        int64 (N,)             Bag.id of each row

Rows are ordered by (bag id, k). The folder is written under a temporary name and renamed
into place, so a half-built cache is never read; a cache whose scenario ids no longer match
the database (bags ingested or removed since) is rebuilt.
"""

from __future__ import annotations

import json
import os
import shutil
import time
import uuid
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
from sqlalchemy.engine import Engine
from sqlmodel import Session, col

from server.data.bag_arrays import BagArrays
from server.data.queries import dataset_id
from server.data.scenarios import build_scenario
from server.db.models import Bag
from server.db.models import Scenario as ScenarioRow
from server.db.query import select_columns
from server.learn.bev import BEVConfig, demo_waypoints, scenario_bev, scenario_state

CACHE_FORMAT = 1  # bump when the files change meaning; old caches are then ignored

ProgressFn = Callable[[int, int], None]  # (scenarios done, total)


class CacheError(ValueError):
    """The dataset cannot be cached (empty, unknown...)."""


@dataclass
class LearningCache:
    """Memory-mapped learning tensors of one dataset (read-only)."""

    folder: Path
    meta: dict[str, Any]
    bev: np.ndarray  # uint8 (N, C, NX, NY)
    state: np.ndarray  # float32 (N, D)
    target: np.ndarray  # float32 (N, K, 2)
    scenario_ids: np.ndarray  # int64 (N,)
    bag_ids: np.ndarray  # int64 (N,)
    reused: bool  # True when an existing cache was opened rather than built

    @property
    def config(self) -> BEVConfig:
        return BEVConfig(**self.meta["config"])

    def __len__(self) -> int:
        return int(self.scenario_ids.shape[0])

    def rows_of_bags(self, bag_ids: list[int]) -> np.ndarray:
        """Row indices (sorted) of the scenarios in these bags."""
        return np.flatnonzero(np.isin(self.bag_ids, np.asarray(bag_ids, dtype=np.int64)))

    def rows_of_scenarios(self, scenario_ids: np.ndarray) -> np.ndarray:
        """Row index of each scenario id (all must be cached)."""
        pos = {int(s): i for i, s in enumerate(self.scenario_ids)}
        return np.asarray([pos[int(s)] for s in scenario_ids], dtype=np.int64)


def cache_key(config: BEVConfig) -> str:
    """Hash of the config and the cache format (part of the folder name)."""
    return f"{config.hash()}-f{CACHE_FORMAT}"


def _scenario_rows(engine: Engine, dataset: str) -> list[tuple[int, int, int, int, str, float]]:
    with Session(engine) as session:
        ds_id = dataset_id(session, dataset)
        rows = session.exec(
            select_columns(
                ScenarioRow.id,
                ScenarioRow.bag_id,
                ScenarioRow.odom_index,
                ScenarioRow.goal_index,
                Bag.arrays_dir,
                Bag.history_s,
            )
            .join(Bag)
            .where(Bag.dataset_id == ds_id)
            .order_by(col(ScenarioRow.bag_id), col(ScenarioRow.k))
        ).all()
    return [(int(a), int(b), int(c), int(d), str(e), float(f)) for a, b, c, d, e, f in rows]


def open_cache(folder: Path, *, reused: bool = True) -> LearningCache:
    """Open a finished cache folder (memory-mapped)."""
    meta = json.loads((folder / "meta.json").read_text())

    def load(name: str) -> np.ndarray:
        return np.load(folder / f"{name}.npy", mmap_mode="r")

    return LearningCache(
        folder=folder,
        meta=meta,
        bev=load("bev"),
        state=load("state"),
        target=load("target"),
        scenario_ids=np.asarray(load("scenario_ids")),
        bag_ids=np.asarray(load("bag_ids")),
        reused=reused,
    )


def build_cache(
    engine: Engine,
    home: Path,
    dataset: str,
    config: BEVConfig | None = None,
    progress: ProgressFn | None = None,
) -> LearningCache:
    """The cached tensors of every scenario of ``dataset`` (built now if absent or stale)."""
    config = config or BEVConfig()
    rows = _scenario_rows(engine, dataset)
    if not rows:
        msg = f"dataset '{dataset}' has no scenarios to learn from; ingest bags with odometry"
        raise CacheError(msg)
    key = cache_key(config)
    final = home / "learn" / f"{dataset}-{key[:12]}"
    wanted_ids = [r[0] for r in rows]
    if (final / "meta.json").is_file():
        cache = open_cache(final)
        if cache.meta.get("key") == key and cache.meta.get("scenario_ids") == wanted_ids:
            return cache
    return _write(home, final, dataset, config, key, rows, progress)


def _write(
    home: Path,
    final: Path,
    dataset: str,
    config: BEVConfig,
    key: str,
    rows: list[tuple[int, int, int, int, str, float]],
    progress: ProgressFn | None,
) -> LearningCache:
    t0 = time.perf_counter()
    n = len(rows)
    tmp = final.parent / f".tmp-{final.name}-{uuid.uuid4().hex[:8]}"
    tmp.mkdir(parents=True)
    try:
        bev = np.lib.format.open_memmap(tmp / "bev.npy", "w+", np.uint8, (n, *config.shape))
        state = np.zeros((n, config.state_dim), dtype=np.float32)
        target = np.zeros((n, config.n_waypoints, 2), dtype=np.float32)
        arrays: BagArrays | None = None
        current_dir = ""
        for i, (_sid, _bag_id, odom_i, goal_i, adir, history_s) in enumerate(rows):
            if adir != current_dir:  # rows are grouped by bag: open each bag's arrays once
                arrays, current_dir = BagArrays(home / adir), adir
            assert arrays is not None
            sc = build_scenario(arrays, odom_i, goal_i, history_s=history_s)
            bev[i] = scenario_bev(sc, config)
            state[i] = scenario_state(sc, config)
            target[i] = demo_waypoints(sc.demo_robot, config.n_waypoints)
            if progress is not None and (i + 1 == n or (i + 1) % 64 == 0):
                progress(i + 1, n)
        bev.flush()
        del bev
        np.save(tmp / "state.npy", state)
        np.save(tmp / "target.npy", target)
        np.save(tmp / "scenario_ids.npy", np.asarray([r[0] for r in rows], dtype=np.int64))
        np.save(tmp / "bag_ids.npy", np.asarray([r[1] for r in rows], dtype=np.int64))
        meta = {
            "dataset": dataset,
            "config": config.to_dict(),
            "key": key,
            "format": CACHE_FORMAT,
            "scenario_ids": [r[0] for r in rows],
            "bag_ids": sorted({r[1] for r in rows}),
            "build_s": time.perf_counter() - t0,
        }
        (tmp / "meta.json").write_text(json.dumps(meta))
        if final.exists():  # stale: move it aside first so the rename below is atomic
            stale = final.parent / f".stale-{final.name}-{uuid.uuid4().hex[:8]}"
            os.replace(final, stale)
            shutil.rmtree(stale, ignore_errors=True)
        try:
            os.replace(tmp, final)
        except OSError:
            if not (final / "meta.json").is_file():
                raise
            # Another process finished the same cache first; theirs is equally good.
            shutil.rmtree(tmp, ignore_errors=True)
    except BaseException:
        shutil.rmtree(tmp, ignore_errors=True)
        raise
    return open_cache(final, reused=False)
