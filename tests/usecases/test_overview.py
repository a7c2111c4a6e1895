"""The overview's column path gives exactly the per-row reference's JSON, and its cache
follows every change of the scores.

Data: generated SYNTHETIC rows inserted directly (no bag, planner or metric is run): two
datasets, bags with SCAND-style tags, scenarios with situation labels (one equal to a bag
tag, some none), two configs of one planner, failed plans (inf) and distances exactly at ε
and at the deviation threshold.
"""

from __future__ import annotations

import json
from datetime import UTC, datetime
from typing import Any

import numpy as np
import pytest
from sqlalchemy import delete, insert, select
from sqlalchemy.engine import Engine

from server.db.models import Bag, Dataset, PlannerConfig, Scenario, Score
from server.usecases import overview, reports
from server.usecases.errors import NotFound

TAGS = ["Sidewalk", "Against Traffic", "Street Crossing", "Large Crowd"]
SITUATIONS = ["crossing", "group", "overtaking", "Sidewalk"]  # "Sidewalk" is also a tag


def _dataset(conn: Any, name: str) -> int:
    return conn.execute(
        insert(Dataset).values(name=name, created_at=datetime.now(UTC)).returning(Dataset.id)
    ).scalar_one()


def _config(conn: Any, planner: str, variant: int) -> int:
    return conn.execute(
        insert(PlannerConfig)
        .values(
            planner=planner,
            config_hash=f"synthetic-{planner}-{variant}",
            config={"SYNTHETIC": True, "variant": variant},
            created_at=datetime.now(UTC),
        )
        .returning(PlannerConfig.id)
    ).scalar_one()


def _bag(
    conn: Any, ds_id: int, name: str, tags: list[str], *, synthetic: bool, n: int, rng: Any
) -> list[int]:
    """A SYNTHETIC-looking bag with ``n`` scenarios; returns their ids in k order."""
    bag_id = conn.execute(
        insert(Bag)
        .values(
            dataset_id=ds_id,
            file_name=f"SYNTHETIC_{name}.bag",
            source_path=f"/nonexistent/SYNTHETIC_{name}.bag",
            sha256=name.encode().hex().ljust(64, "0"),
            size_bytes=0,
            robot="jackal",
            has_lidar=True,
            synthetic=synthetic,
            duration_s=float(n),
            t0_ns=0,
            n_odom=0,
            n_scans=0,
            arrays_dir=f"arrays/{name}",
            params_hash="synthetic",
            ingest_params={"SYNTHETIC": True},
            tags=tags,
            warnings=[],
            history_s=2.0,
            goal_distance_m=10.0,
            stride_s=0.5,
            created_at=datetime.now(UTC),
        )
        .returning(Bag.id)
    ).scalar_one()
    ids = []
    for k in range(n):
        sits = sorted(rng.choice(SITUATIONS, size=int(rng.integers(0, 3)), replace=False))
        labels = tags + [s for s in sits if s not in tags]
        if k % 7 == 3:
            labels = labels + ["Sidewalk"]  # a situation named like a tag: not a situation
        ids.append(
            conn.execute(
                insert(Scenario)
                .values(
                    bag_id=bag_id,
                    k=k,
                    t_s=2.0 + k,
                    t_ns=int((2.0 + k) * 1e9),
                    odom_index=k,
                    goal_index=k + 1,
                    x_odom=0.0,
                    y_odom=0.0,
                    yaw_odom=0.0,
                    goal_x_odom=10.0,
                    goal_y_odom=0.0,
                    goal_x_robot=10.0,
                    goal_y_robot=0.0,
                    demo_length_m=10.0,
                    labels=labels,
                )
                .returning(Scenario.id)
            ).scalar_one()
        )
    return ids


def _scores(conn: Any, scenario_ids: list[int], pc_id: int, rng: Any) -> None:
    d = rng.lognormal(0.2, 0.9, size=len(scenario_ids))
    d[rng.random(d.size) < 0.1] = np.inf  # failed plans
    d[rng.random(d.size) < 0.05] = 1.0  # ties at ε: compliant
    d[rng.random(d.size) < 0.05] = 3.0  # ties at the deviation threshold: not a deviation
    conn.execute(
        insert(Score),
        [
            {
                "scenario_id": sid,
                "planner_config_id": pc_id,
                "hausdorff": float(h),
                "status": "failed" if np.isinf(h) else "ok",
                "reason": "SYNTHETIC failure" if np.isinf(h) else "",
                "duration_s": 0.01,
                "n_path": 0 if np.isinf(h) else 10,
                "created_at": datetime.now(UTC),
            }
            for sid, h in zip(scenario_ids, d, strict=True)
        ],
    )


@pytest.fixture
def data(engine: Engine) -> dict[str, Any]:
    rng = np.random.default_rng(3)
    with engine.begin() as conn:
        ds = _dataset(conn, "SYNTHETIC-a")
        other = _dataset(conn, "SYNTHETIC-b")
        _dataset(conn, "SYNTHETIC-empty")
        # hybrid's config is the oldest (lowest id) but its scores come last (below).
        hy = _config(conn, "hybrid", 0)
        mb1, mb2 = _config(conn, "move_base", 1), _config(conn, "move_base", 2)
        sl = _config(conn, "straight_line", 0)
        bags = [
            _bag(
                conn,
                ds,
                f"a{i}",
                sorted(rng.choice(TAGS, 2, replace=False)),
                synthetic=i > 0,
                n=40,
                rng=rng,
            )
            for i in range(4)
        ]
        for sids in bags:
            for pc in (mb1, mb2, sl):
                _scores(conn, sids, pc, rng)
        # hybrid scored from the third bag on: it first appears after every other config,
        # although its id is the lowest.
        for sids in bags[2:]:
            _scores(conn, sids, hy, rng)
        other_ids = _bag(conn, other, "b0", ["Sidewalk"], synthetic=True, n=30, rng=rng)
        _scores(conn, other_ids, sl, rng)
    overview.clear_cache()
    return {"rng": rng, "mb1": mb1, "bags": bags, "hy": hy}


def _same(a: Any, b: Any) -> None:
    # Equal as JSON text: key order, list order and every float's repr.
    assert json.dumps(a) == json.dumps(b)


def _reference_compliance(engine: Engine, dataset: str, **kw: float) -> dict[str, Any]:
    return reports.compliance(reports.scores_of(engine, dataset), dataset, **kw)


def _reference_cdf(engine: Engine, dataset: str, planners: list[str] | None) -> dict[str, Any]:
    return reports.cdf_series(reports.scores_of(engine, dataset, planners), dataset)


def test_compliance_equals_the_reference(engine: Engine, data: dict[str, Any]) -> None:
    got = overview.compliance_of(engine, "SYNTHETIC-a")
    _same(got, _reference_compliance(engine, "SYNTHETIC-a"))
    assert [r["label"] for r in got["data"]] == [
        f"move_base#{data['mb1']}",
        f"move_base#{data['mb1'] + 1}",
        "straight_line",
        "hybrid",
    ]
    assert {r["label"]: r["total"]["n"] for r in got["data"]}["hybrid"] == 80
    assert all("Sidewalk" not in r["per_situation"] for r in got["data"])
    _same(
        overview.compliance_of(engine, "SYNTHETIC-a", eps_m=0.5, deviation_m=2.0),
        _reference_compliance(engine, "SYNTHETIC-a", eps_m=0.5, deviation_m=2.0),
    )
    _same(
        overview.compliance_of(engine, "SYNTHETIC-b"),
        _reference_compliance(engine, "SYNTHETIC-b"),
    )


@pytest.mark.parametrize("planners", [None, ["move_base"], ["hybrid", "straight_line"]])
def test_cdf_equals_the_reference(
    engine: Engine, data: dict[str, Any], planners: list[str] | None
) -> None:
    _same(
        overview.cdf_of(engine, "SYNTHETIC-a", planners),
        _reference_cdf(engine, "SYNTHETIC-a", planners),
    )


def test_the_cache_follows_new_and_deleted_scores(engine: Engine, data: dict[str, Any]) -> None:
    first = overview.compliance_of(engine, "SYNTHETIC-a")
    assert overview.compliance_of(engine, "SYNTHETIC-a") is first  # kept
    rng = data["rng"]
    with engine.begin() as conn:
        _scores(conn, data["bags"][0], data["hy"], rng)  # hybrid on the first bag too
    after_insert = overview.compliance_of(engine, "SYNTHETIC-a")
    _same(after_insert, _reference_compliance(engine, "SYNTHETIC-a"))
    assert {r["label"]: r["total"]["n"] for r in after_insert["data"]}["hybrid"] == 120
    _same(overview.cdf_of(engine, "SYNTHETIC-a"), _reference_cdf(engine, "SYNTHETIC-a", None))

    # Delete the newest bag (its scenarios and scores cascade) and add one of the same size
    # and scores count: SQLite may hand out the deleted rows' ids again.
    with engine.begin() as conn:
        ds = conn.execute(select(Dataset.id).where(Dataset.name == "SYNTHETIC-b")).scalar_one()
        conn.execute(delete(Bag).where(Bag.dataset_id == ds))
        sids = _bag(conn, ds, "b1", ["Large Crowd"], synthetic=False, n=30, rng=rng)
        _scores(conn, sids, data["mb1"], rng)
    _same(
        overview.compliance_of(engine, "SYNTHETIC-b"),
        _reference_compliance(engine, "SYNTHETIC-b"),
    )
    _same(overview.cdf_of(engine, "SYNTHETIC-b"), _reference_cdf(engine, "SYNTHETIC-b", None))


def test_unknown_datasets_and_missing_scores_are_not_found(
    engine: Engine, data: dict[str, Any]
) -> None:
    with pytest.raises(NotFound, match="nope"):
        overview.compliance_of(engine, "nope")
    with pytest.raises(NotFound, match="'SYNTHETIC-empty' has no scores yet"):
        overview.compliance_of(engine, "SYNTHETIC-empty")
    with pytest.raises(NotFound, match="no scores yet for cohan"):
        overview.cdf_of(engine, "SYNTHETIC-a", ["cohan"])
    # The same messages as the per-row path's.
    with pytest.raises(NotFound, match="no scores yet for cohan"):
        reports.scores_of(engine, "SYNTHETIC-a", ["cohan"])
