"""Evaluation stores each scored path exactly, beside its score."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from sqlmodel import Session, select

from server.db.models import Score, ScorePath
from server.eval.stored_paths import PATH_KEY, decode_path, encode_path, load_paths, split_paths


def test_encode_decode_round_trip_is_exact() -> None:
    path = np.random.default_rng(0).normal(size=(57, 2)) * 7
    assert np.array_equal(decode_path(encode_path(path)), path)
    assert decode_path(encode_path(np.zeros((0, 2)))).shape == (0, 2)
    with pytest.raises(ValueError, match=r"shape \(N, 2\)"):
        encode_path(np.zeros((4, 3)))
    with pytest.raises(ValueError, match="not a whole number"):
        decode_path(b"\x00" * 24)


def test_split_paths_leaves_the_rows_alone() -> None:
    rows = [{"scenario_id": 1, "hausdorff": 0.5, PATH_KEY: b"x" * 16}, {"scenario_id": 2}]
    scores, paths = split_paths(rows)
    assert scores == [{"scenario_id": 1, "hausdorff": 0.5}, {"scenario_id": 2}]
    assert paths == [(1, b"x" * 16)]
    assert PATH_KEY in rows[0]  # the caller's dict is not changed


def test_evaluate_stores_the_scored_paths(home: Path, engine) -> None:
    from server.data.ingest import ingest_paths
    from server.data.queries import load_scenario
    from server.eval.evaluate import PlannerSpec, evaluate
    from server.eval.hausdorff import hausdorff
    from server.planners.registry import make_planner
    from server.sim.generate import generate

    generate(home.parent / "bags", bags=1, seconds=16, seed=2, lidar_h_res_deg=8.0, camera=False)
    ingest_paths([home.parent / "bags"], "d", engine=engine, home=home)
    [o] = evaluate("d", [PlannerSpec("straight_line")], engine=engine, home=home)
    planner = make_planner("straight_line")
    with Session(engine) as s:
        scores = s.exec(select(Score)).all()
        assert scores and len(s.exec(select(ScorePath)).all()) == len(scores)
        for score in scores:
            stored = load_paths(s, score.scenario_id)[o.planner_config_id]
            sc = load_scenario(engine, score.scenario_id)
            assert np.array_equal(stored, planner.plan(sc).path_robot)  # deterministic planner
            assert stored.shape[0] == score.n_path
            assert hausdorff(stored, sc.demo_robot) == score.hausdorff
    # A rerun stores nothing twice (the same ignore-duplicates rule as the scores).
    evaluate("d", [PlannerSpec("straight_line")], engine=engine, home=home)
    with Session(engine) as s:
        assert len(s.exec(select(ScorePath)).all()) == len(scores)
