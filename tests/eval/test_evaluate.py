"""Batch evaluation: stored once per (scenario, planner config), resumable, parallel-safe."""

from __future__ import annotations

from pathlib import Path

import pytest
from sqlmodel import Session, select

from server.data.ingest import ingest_paths
from server.db.models import PlannerConfig, Score
from server.eval.evaluate import EvaluateError, PlannerSpec, evaluate, store_scores
from server.eval.results import load_scores, summary_table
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
