from __future__ import annotations

import math

import numpy as np
import pytest

from server.data.queries import load_scenario
from server.eval.evaluate import score_path
from server.planners.registry import make_planner
from tests.api.conftest import assert_error, auth


def test_list(client) -> None:
    body = client.get("/planners").json()
    names = [p["name"] for p in body["data"]]
    assert {"straight_line", "move_base", "cohan"} <= set(names)
    mb = next(p for p in body["data"] if p["name"] == "move_base")
    assert mb["doc"] and all({"name", "type", "default"} <= set(x) for x in mb["parameters"])
    assert_error(client.get("/planners/nope"), 404, "not_found")


@pytest.mark.parametrize("planner", ["straight_line", "move_base"])
def test_plan_equals_score_path(client, env, tokens, planner) -> None:
    sid = client.get("/scenarios").json()["data"][3]["id"]
    r = client.post(
        f"/planners/{planner}/plan", json={"scenario_id": sid}, headers=auth(tokens["experimenter"])
    )
    assert r.status_code == 200, r.text
    body = r.json()
    sc = load_scenario(env.engine, sid)
    own = make_planner(planner).plan(sc).path_robot
    expected = score_path(np.asarray(body["path_robot"]), sc.demo_robot)["hausdorff"]
    assert body["hausdorff"] == pytest.approx(expected, abs=1e-3)
    assert body["hausdorff"] == pytest.approx(score_path(own, sc.demo_robot)["hausdorff"], abs=1e-3)
    assert body["compliant"] == (body["hausdorff"] <= 1.0) and body["failed"] is False
    assert body["synthetic"] is True and math.isfinite(body["duration_s"])


def test_plan_errors(client, tokens) -> None:
    h = auth(tokens["experimenter"])
    sid = client.get("/scenarios").json()["data"][0]["id"]
    assert_error(
        client.post("/planners/nope/plan", json={"scenario_id": sid}, headers=h), 404, "not_found"
    )
    err = assert_error(
        client.post(
            "/planners/move_base/plan",
            json={"scenario_id": sid, "parameters": {"bogus_param": 1}},
            headers=h,
        ),
        422,
        "validation_error",
    )
    assert "bogus_param" in err["message"]
    assert_error(
        client.post("/planners/move_base/plan", json={"scenario_id": 99999}, headers=h),
        404,
        "not_found",
    )
    assert_error(
        client.post("/planners/move_base/plan", json={}, headers=h), 422, "validation_error"
    )


@pytest.mark.parametrize("planner", ["bc", "hybrid"])
def test_learned_planner_without_checkpoint_is_422_naming_it(client, tokens, planner) -> None:
    h = auth(tokens["experimenter"])
    r = client.post(f"/planners/{planner}/plan", json={"scenario_id": 1}, headers=h)
    err = assert_error(r, 422, "validation_error")
    assert "checkpoint" in err["message"] and "sidewalk train" in err["message"]
    bev = client.get("/scenarios/1/bev.png", params={"planners": planner}, headers=h)
    assert "checkpoint" in assert_error(bev, 422, "validation_error")["message"]


def test_absurdly_fine_parameters_are_refused_not_run(client, tokens) -> None:
    body = {"scenario_id": 1, "parameters": {"spacing_m": 1e-7}}
    r = client.post("/planners/straight_line/plan", json=body, headers=auth(tokens["experimenter"]))
    assert "spacing_m must be >= 0.005" in assert_error(r, 422, "validation_error")["message"]
