"""Batch evaluation: stored once per (scenario, planner config), resumable, parallel-safe."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest
from sqlmodel import Session, col, select

from server.data.ingest import ingest_paths
from server.db.models import PlannerConfig, Score
from server.eval.evaluate import (
    EvaluateError,
    PlannerSpec,
    evaluate,
    score_path,
    score_plan,
    store_scores,
)
from server.eval.results import load_scores, summary_table
from server.planners.base import PlanResult
from tests.data.test_ingest import lidar_bag


@pytest.fixture
def dataset(engine, home: Path, tmp_path: Path) -> str:
    bag = lidar_bag(tmp_path / "A_Jackal_Test_Test_Mon_Dec_14_1.bag", n_odom=1500)
    (tmp_path / "tags.csv").write_text(f'bag,tags\n{bag.name},"Sidewalk"\n')
    (tmp_path / "situations.csv").write_text(
        f"bag,situation,t_start_s,t_end_s\n{bag.name},narrow_doorway,0.0,5.0\n"
    )
    [o] = ingest_paths([bag], "d", engine=engine, home=home)
    assert o.status == "ingested"
    return "d"


def scores(engine) -> dict[int, float]:
    with Session(engine) as s:
        return {r.scenario_id: r.hausdorff for r in s.exec(select(Score)).all()}


def test_parallel_equals_serial_and_resume(engine, home: Path, dataset: str) -> None:
    [o] = evaluate(dataset, [PlannerSpec("straight_line")], engine=engine, home=home, jobs=1)
    serial = scores(engine)
    assert o.n_scored == len(serial) > 0 and o.n_already == 0
    # Lose some results (as if killed mid-run), then resume with 2 workers.
    with Session(engine) as s:
        for row in s.exec(select(Score).where(Score.scenario_id % 3 == 0)).all():
            s.delete(row)
        s.commit()
    [o2] = evaluate(dataset, [PlannerSpec("straight_line")], engine=engine, home=home, jobs=2)
    assert o2.n_scored == len([k for k in serial if k % 3 == 0])
    assert scores(engine) == serial  # same values, nothing duplicated


def test_each_config_is_its_own_result(engine, home: Path, dataset: str) -> None:
    [o] = evaluate(dataset, [PlannerSpec("straight_line")], engine=engine, home=home)
    evaluate(
        dataset, [PlannerSpec("straight_line", (("spacing_m", "0.5"),))], engine=engine, home=home
    )
    with Session(engine) as s:
        configs = s.exec(select(PlannerConfig)).all()
        assert sorted(c.config["spacing_m"] for c in configs) == [0.05, 0.5]
        n = len(s.exec(select(Score)).all())
    assert n == 2 * o.n_scored


def test_summary_splits_tags_and_situations(engine, home: Path, dataset: str) -> None:
    [o] = evaluate(dataset, [PlannerSpec("straight_line")], engine=engine, home=home)
    t = summary_table(load_scores(engine, dataset), o.planner_config_id)
    assert set(t.per_tag) == {"Sidewalk"}
    assert set(t.per_situation) == {"narrow_doorway"}
    assert t.per_tag["Sidewalk"].n == t.total.n
    assert 0 < t.per_situation["narrow_doorway"].n < t.total.n
    assert t.synthetic is False
    assert t.total.pct_compliant == 100.0  # straight drive, straight plan


def test_unknown_dataset(engine, home: Path) -> None:
    with pytest.raises(EvaluateError, match="no dataset named 'x'"):
        evaluate("x", [PlannerSpec("straight_line")], engine=engine, home=home)


def test_store_scores_counts_only_the_new_rows(engine, home: Path, dataset: str) -> None:
    """Job progress adds up these counts; on PostgreSQL they rely on the engine keeping the
    driver's rowcount for INSERT (SQLAlchemy reports -1 otherwise)."""
    [o] = evaluate(dataset, [PlannerSpec("straight_line")], engine=engine, home=home)
    with Session(engine) as s:
        rows = [
            r.model_dump(exclude={"id", "planner_config_id", "created_at"})
            for r in s.exec(select(Score).order_by(Score.scenario_id)).all()
        ]
        for row in s.exec(select(Score).where(Score.scenario_id % 2 == 0)).all():
            s.delete(row)
        s.commit()
    assert store_scores(engine, o.planner_config_id, rows) == sum(
        r["scenario_id"] % 2 == 0 for r in rows
    )
    assert store_scores(engine, o.planner_config_id, rows) == 0


DEMO = np.column_stack([np.linspace(0.0, 10.0, 101), np.zeros(101)])


def test_score_plan_fails_to_inf_and_scores_the_rest_as_planned() -> None:
    failed = score_plan(PlanResult.failure("navfn: no route", 0.1), DEMO)
    assert failed == {
        "hausdorff": math.inf,
        "frechet": None,
        "ade": None,
        "fde": None,
        "status": "failed",
        "reason": "navfn: no route",
    }
    half = np.column_stack([np.linspace(0.0, 5.0, 51), np.full(51, 0.5)])
    partial = score_plan(PlanResult(half, 0.1, status="partial", reason="budget"), DEMO)
    assert partial == {**score_path(half, DEMO), "status": "partial", "reason": "budget"}
    assert partial["hausdorff"] == pytest.approx(math.hypot(5.0, 0.5))  # as planned: short
    ok = score_plan(PlanResult(DEMO, 0.1), DEMO)
    assert ok["hausdorff"] == 0.0 and ok["status"] == "ok" and ok["reason"] == ""


def test_batch_evaluation_stores_status_and_reason(engine, home: Path, dataset: str) -> None:
    # A global_planner whose lethal threshold is 1 finds every cell an obstacle: all fail.
    never = PlannerSpec("cohan", (("lethal_cost", "1"), ("allow_unknown", "false")))
    # Five A* expansions never reach a goal 10 m away: every plan is partial.
    short = PlannerSpec("human_aware", (("max_expansions", "5"),))
    failed, partial = evaluate(dataset, [never, short], engine=engine, home=home)
    with Session(engine) as s:
        rows = s.exec(select(Score).order_by(col(Score.scenario_id))).all()
    by_config: dict[int, list[Score]] = {}
    for r in rows:
        by_config.setdefault(r.planner_config_id, []).append(r)
    fails, partials = by_config[failed.planner_config_id], by_config[partial.planner_config_id]
    assert len(fails) == failed.n_scored > 0 and len(partials) == partial.n_scored > 0
    for r in fails:
        assert r.status == "failed" and "goal cell is an obstacle to the planner" in r.reason
        assert r.hausdorff == math.inf and r.frechet is None and r.n_path == 0
    for r in partials:
        assert r.status == "partial" and "budget of 5 expansions ran out" in r.reason
        assert math.isfinite(r.hausdorff) and r.hausdorff > 1.0 and r.n_path >= 2
    # Existing readers see the failed plans as never compliant.
    summary = summary_table(load_scores(engine, dataset), failed.planner_config_id).total
    assert summary.pct_compliant == 0.0
