"""Shared test data for the learning tests: a tiny generated, ingested, move_base-scored home.

Built once per test session (``prepared_root``) and copied into each test's SIDEWALK_HOME
(``engine_on_copy``), so tests can write splits and checkpoints without seeing each other's.
Dataset ``campus``: 4 generated 40 s Jackal bags (the default split puts bags 1 and 3 in
train, 2 in val, 4 in test; the train bags hold non-compliant move_base scenarios).
Dataset ``lab``: 1 lab-family bag (out of distribution).
"""

from __future__ import annotations

import os
import shutil
from pathlib import Path

import pytest
from sqlalchemy.engine import Engine, make_url

from server.learn.bev import BEVConfig
from server.learn.train import TrainConfig
from tests.conftest import ON_POSTGRES, create_database, drop_database

# Tiny and single-threaded: a few tenths of a second per model, bit-identical reruns.
TINY_BEV = BEVConfig(resolution_m=0.2)
TINY = TrainConfig(epochs=3, width=8, batch_size=32, bev=TINY_BEV, num_threads=1)

_PREPARED: dict[str, Path] = {}  # "root": the prepared home
_PREPARED_URL: dict[str, str] = {}  # "url": its database


def prepared_root(factory: pytest.TempPathFactory) -> Path:
    """The prepared home (built on first use in this process)."""
    if "root" in _PREPARED:
        return _PREPARED["root"]
    from server.data.ingest import ingest_paths
    from server.db import migrate
    from server.db.engine import make_engine
    from server.eval.evaluate import PlannerSpec, evaluate
    from server.sim.generate import generate

    base = factory.mktemp("learn-data")
    root, gen = base / "home", base / "gen"
    campus = generate(
        gen,
        family="campus",
        robot="jackal",
        bags=4,
        seconds=40,
        seed=5,
        lidar_h_res_deg=4.0,
        camera=False,
    )
    lab = generate(
        gen,
        family="lab",
        robot="jackal",
        bags=1,
        seconds=30,
        seed=5,
        lidar_h_res_deg=4.0,
        camera=False,
        first_id=50,
    )
    root.mkdir()
    # On PostgreSQL the prepared data is a database each test gets a copy of (a template).
    url = create_database() if ON_POSTGRES else f"sqlite:///{root / 'sidewalk.db'}"
    _PREPARED_URL["url"] = url
    migrate.upgrade(url=url)
    engine = make_engine(url)
    for paths, name in ((campus, "campus"), (lab, "lab")):
        outcomes = ingest_paths(paths, name, engine=engine, home=root)
        assert all(o.status == "ingested" for o in outcomes), [o.message for o in outcomes]
        evaluate(name, [PlannerSpec("move_base")], engine=engine, home=root)
    # Closes the WAL, so a file copy is a complete database; on PostgreSQL, a template must
    # have no connection when it is copied.
    engine.dispose()
    _PREPARED["root"] = root
    return root


def drop_prepared() -> None:
    """Drop the prepared PostgreSQL database (at the end of the session)."""
    url = _PREPARED_URL.pop("url", None)
    if ON_POSTGRES and url is not None:
        drop_database(url)


def engine_on_copy(home: Path, root: Path) -> Engine:
    """Copy the prepared data into ``home`` (the test's SIDEWALK_HOME) and open it."""
    from server.db.engine import get_engine

    shutil.copytree(root, home)
    if ON_POSTGRES:
        # Replace the test's empty database (same name, so the home fixture still drops it).
        url = os.environ["SIDEWALK_DATABASE_URL"]
        drop_database(url)
        create_database(
            template=make_url(_PREPARED_URL["url"]).database, name=make_url(url).database
        )
    return get_engine()
