"""GET /bags/{id}/timeline: one call gives a bag's scenarios in time order, their odom poses
and every scored planner configuration's Hausdorff, aligned by scenario."""

from __future__ import annotations

import math

from fastapi.testclient import TestClient
from sqlmodel import Session, col, select

from server.db.models import PlannerConfig, Scenario, Score
from tests.api.conftest import Env, assert_error


def _bag_id(client: TestClient) -> int:
    [bag] = client.get("/bags", params={"dataset": "sim"}).json()["data"]
    return int(bag["id"])


def test_columns_match_the_stored_rows(client: TestClient, env: Env) -> None:
    bag_id = _bag_id(client)
    body = client.get(f"/bags/{bag_id}/timeline").json()
    assert body["bag_id"] == bag_id and body["dataset"] == "sim" and body["synthetic"] is True
    assert body["eps_m"] == 1.0 and body["deviation_m"] == 3.0
    with Session(env.engine) as s:  # type: ignore[arg-type]
        rows = s.exec(select(Scenario).where(Scenario.bag_id == bag_id)).all()
        scores = s.exec(
            select(Score, PlannerConfig).join(
                PlannerConfig, col(Score.planner_config_id) == col(PlannerConfig.id)
            )
        ).all()
    by_id = {r.id: r for r in rows}
    assert len(body["scenario_ids"]) == len(rows) > 5
    assert body["t_s"] == sorted(body["t_s"])
    for i, sid in enumerate(body["scenario_ids"]):
        r = by_id[sid]
        assert body["t_s"][i] == r.t_s
        assert (body["x_odom_m"][i], body["y_odom_m"][i]) == (r.x_odom, r.y_odom)
        assert body["yaw_odom_rad"][i] == r.yaw_odom
    assert sorted(p["label"] for p in body["planners"]) == ["move_base", "straight_line"]
    position = {sid: i for i, sid in enumerate(body["scenario_ids"])}
    for p in body["planners"]:
        want = {sc.scenario_id: sc for sc, pc in scores if pc.id == p["planner_config_id"]}
        assert len(p["hausdorff_m"]) == len(p["status"]) == len(rows)
        for sid, sc in want.items():
            h = p["hausdorff_m"][position[sid]]
            assert (h is None) == (not math.isfinite(sc.hausdorff))
            if h is not None:
                assert h == sc.hausdorff
            assert p["status"][position[sid]] == sc.status


def test_agrees_with_the_queue_of_each_planner(client: TestClient) -> None:
    bag_id = _bag_id(client)
    body = client.get(f"/bags/{bag_id}/timeline").json()
    for p in body["planners"]:
        queue = client.get(
            "/review/queue",
            params={"bag_id": bag_id, "planner": p["planner"], "sort": "time", "limit": 500},
        ).json()
        got = dict(zip(body["scenario_ids"], p["hausdorff_m"], strict=True))
        assert {it["id"]: it["hausdorff"] for it in queue["data"]} == {
            it["id"]: got[it["id"]] for it in queue["data"]
        }


def test_a_second_config_gets_its_own_label_and_a_failed_plan_is_null(
    client: TestClient, env: Env
) -> None:
    bag_id = _bag_id(client)
    first = client.get(f"/bags/{bag_id}/timeline").json()
    sid = first["scenario_ids"][2]
    with Session(env.engine) as s:  # type: ignore[arg-type]
        pc = PlannerConfig(planner="move_base", config_hash="f" * 64, config={"test": 1})
        s.add(pc)
        s.commit()
        s.refresh(pc)
        assert pc.id is not None
        s.add(Score(scenario_id=sid, planner_config_id=pc.id, hausdorff=math.inf,
                    status="failed", reason="no path", duration_s=0.01, n_path=0))  # fmt: skip
        s.commit()
        new_id = pc.id
    body = client.get(f"/bags/{bag_id}/timeline").json()
    labels = {p["label"]: p for p in body["planners"]}
    assert f"move_base#{new_id}" in labels and "straight_line" in labels
    assert sum(1 for name in labels if name.startswith("move_base#")) == 2
    added = labels[f"move_base#{new_id}"]
    i = body["scenario_ids"].index(sid)
    assert added["hausdorff_m"][i] is None and added["status"][i] == "failed"
    assert all(h is None for k, h in enumerate(added["hausdorff_m"]) if k != i)
    assert all(st is None for k, st in enumerate(added["status"]) if k != i)


def test_unknown_bag_is_404(client: TestClient) -> None:
    err = assert_error(client.get("/bags/999/timeline"), 404, "not_found")
    assert "999" in err["message"]
