from __future__ import annotations

import pytest
from sqlmodel import Session, select

from server.db.models import Score
from tests.api.conftest import assert_error


def test_list_pagination(client) -> None:
    full = client.get("/scenarios", params={"dataset": "sim", "limit": 500}).json()
    n = full["count"]
    assert n == len(full["data"]) > 3
    page = client.get("/scenarios", params={"dataset": "sim", "limit": 2, "offset": 1}).json()
    assert page["count"] == n
    assert [s["id"] for s in page["data"]] == [s["id"] for s in full["data"][1:3]]
    assert all(s["synthetic"] for s in full["data"])


def test_filters(client, env) -> None:
    all_ = client.get("/scenarios", params={"limit": 500}).json()
    bag_id = all_["data"][0]["bag_id"]
    assert client.get("/scenarios", params={"bag_id": bag_id}).json()["count"] == all_["count"]
    assert client.get("/scenarios", params={"bag_id": 999}).json()["count"] == 0
    assert client.get("/scenarios", params={"robot": "spot"}).json()["count"] == 0
    labels = {lab for s in all_["data"] for lab in s["labels"]}
    if labels:
        lab = sorted(labels)[0]
        got = client.get("/scenarios", params={"label": lab, "limit": 500}).json()
        assert got["count"] == sum(lab in s["labels"] for s in all_["data"])
    with Session(env.engine) as s:
        scores = s.exec(select(Score)).all()
    yes = client.get(
        "/scenarios", params={"planner": "straight_line", "compliant": True, "limit": 500}
    ).json()
    no = client.get(
        "/scenarios", params={"planner": "straight_line", "compliant": False, "limit": 500}
    ).json()
    assert yes["count"] + no["count"] == all_["count"]
    assert all(s["hausdorff"] is not None and s["hausdorff"] <= 1.0 for s in yes["data"])
    band = client.get(
        "/scenarios",
        params={"planner": "move_base", "hausdorff_min": 0.5, "hausdorff_max": 2.0, "limit": 500},
    ).json()
    assert all(0.5 <= s["hausdorff"] <= 2.0 for s in band["data"])
    assert len(scores) == 2 * all_["count"]
    assert client.get("/scenarios", params={"planner": "cohan"}).json() == {"data": [], "count": 0}


def test_422s(client) -> None:
    assert_error(client.get("/scenarios", params={"limit": 501}), 422, "validation_error")
    assert_error(client.get("/scenarios", params={"offset": -1}), 422, "validation_error")
    err = assert_error(
        client.get("/scenarios", params={"compliant": True}), 422, "validation_error"
    )
    assert "planner" in err["message"]


def test_detail(client) -> None:
    sid = client.get("/scenarios").json()["data"][0]["id"]
    d = client.get(f"/scenarios/{sid}").json()
    assert d["id"] == sid and d["demo_robot"][0] == [0.0, 0.0]
    assert d["demo_robot"][-1] == pytest.approx(d["goal_robot"], abs=1e-3)
    assert {s["planner"] for s in d["scores"]} == {"straight_line", "move_base"}
    assert_error(client.get("/scenarios/99999"), 404, "not_found")


def test_bev_png(client) -> None:
    sid = client.get("/scenarios").json()["data"][0]["id"]
    r = client.get(
        f"/scenarios/{sid}/bev.png", params={"planners": "move_base", "layers": "costmap,people"}
    )
    assert r.status_code == 200 and r.headers["content-type"] == "image/png"
    assert r.content[:8] == b"\x89PNG\r\n\x1a\n"
    assert_error(
        client.get(f"/scenarios/{sid}/bev.png", params={"layers": "x"}), 422, "validation_error"
    )
    assert_error(
        client.get(f"/scenarios/{sid}/bev.png", params={"planners": "nope"}), 404, "not_found"
    )
    assert_error(client.get("/scenarios/99999/bev.png"), 404, "not_found")
