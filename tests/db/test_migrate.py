"""Alembic is the only way the schema is created, and it goes both ways."""

from __future__ import annotations

from pathlib import Path

from sqlalchemy import inspect

from server.db import migrate
from server.db.engine import get_engine

TABLES = {
    "dataset",
    "bag",
    "baglabel",
    "scenario",
    "scenariolabel",
    "plannerconfig",
    "score",
    "learningsplit",
    "checkpoint",
    "playbackrun",
    "playbackstep",
    "apitoken",
    "annotation",
}


def head_revision() -> str | None:
    """The newest revision in alembic/versions (so adding a migration needs no edit here)."""
    from alembic.script import ScriptDirectory

    return ScriptDirectory.from_config(migrate.alembic_config()).get_current_head()


def test_upgrade_creates_schema_and_downgrade_removes_it(home: Path) -> None:
    migrate.upgrade()
    eng = get_engine()
    assert TABLES <= set(inspect(eng).get_table_names())
    assert migrate.current() == head_revision()
    migrate.downgrade("base")
    assert not TABLES & set(inspect(eng).get_table_names())
    assert migrate.current() is None
    migrate.upgrade()
    assert TABLES <= set(inspect(eng).get_table_names())


def test_models_match_migrations(home: Path) -> None:
    """An autogenerate diff against the migrated database is empty (no unmigrated change)."""
    from alembic.autogenerate import compare_metadata
    from alembic.migration import MigrationContext
    from sqlmodel import SQLModel

    import server.db.models  # noqa: F401

    migrate.upgrade()
    with get_engine().connect() as conn:
        diff = compare_metadata(
            MigrationContext.configure(conn, opts={"compare_type": True}), SQLModel.metadata
        )
    assert diff == []


def test_0006_marks_old_failure_markers_failed(home: Path) -> None:
    """Scores stored before plan statuses: paths of <= 1 point become failed with inf."""
    import math

    from sqlmodel import Session, select

    from server.db.models import Bag, Dataset, PlannerConfig, Scenario, Score

    migrate.upgrade()
    eng = get_engine()
    with Session(eng) as s:
        ds = Dataset(name="d")
        s.add(ds)
        s.flush()
        bag = Bag(
            dataset_id=ds.id, file_name="b.bag", source_path="/b.bag", sha256="0" * 64,
            size_bytes=1, robot="jackal", has_lidar=True, synthetic=True, duration_s=1.0,
            t0_ns=0, n_odom=1, n_scans=1, arrays_dir="a", params_hash="p", ingest_params={},
            history_s=2.0, goal_distance_m=10.0, stride_s=1.0,
        )  # fmt: skip
        pc = PlannerConfig(planner="cohan", config_hash="h", config={})
        s.add_all([bag, pc])
        s.flush()
        for k, n_path in enumerate((0, 1, 40)):
            sc = Scenario(
                bag_id=bag.id, k=k, t_s=k, t_ns=k, odom_index=k, goal_index=k + 1, x_odom=0,
                y_odom=0, yaw_odom=0, goal_x_odom=10, goal_y_odom=0, goal_x_robot=10,
                goal_y_robot=0, demo_length_m=10,
            )  # fmt: skip
            s.add(sc)
            s.flush()
            h = math.inf if n_path == 0 else 10.0 if n_path == 1 else 0.3
            s.add(Score(scenario_id=sc.id, planner_config_id=pc.id, hausdorff=h, frechet=h,
                        duration_s=0.1, n_path=n_path))  # fmt: skip
        s.commit()
    migrate.downgrade("0005")
    migrate.upgrade()
    with Session(eng) as s:
        got = [(r.n_path, r.status, r.hausdorff, r.frechet) for r in s.exec(select(Score))]
        reasons = {r.reason for r in s.exec(select(Score)) if r.status == "failed"}
    assert sorted(got, key=lambda g: g[3] or 0) == [
        (0, "failed", math.inf, None),
        (0, "failed", math.inf, None),
        (40, "ok", 0.3, 0.3),
    ]
    assert reasons == {"no path (scored before plan statuses were stored)"}
