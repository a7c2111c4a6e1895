"""The review-dashboard endpoints: scene payload, deferred layers, camera, 3-D views."""

from __future__ import annotations

import base64
import socket
from collections.abc import Iterator

import numpy as np
import pytest
from fastapi.testclient import TestClient

from server.viz.schema import ScenePublic
from tests.api.conftest import assert_error, auth, make_client
from tests.utils.scenes import PLANNERS, SceneEnv, embedded_node_names, scene_env

ROOT = "http://testserver"  # payload URLs are absolute paths (they include /api/v1)


@pytest.fixture(scope="module")
def env(tmp_path_factory: pytest.TempPathFactory) -> Iterator[SceneEnv]:
    with scene_env(tmp_path_factory.mktemp("scenes")) as e:
        yield e


@pytest.fixture(scope="module")
def client(env: SceneEnv) -> Iterator[TestClient]:
    with make_client() as c:
        yield c


@pytest.fixture(scope="module")
def tokens(env: SceneEnv) -> dict[str, str]:
    from sqlmodel import Session

    from server.usecases.tokens import create_token

    with Session(env.engine) as session:
        return {
            role: create_token(session, name=f"scenes-{role}", role=role)[1]
            for role in ("viewer", "experimenter")
        }


def test_scene_payload(client: TestClient, env: SceneEnv) -> None:
    sid = env.scenario_ids[1]
    r = client.get(f"/scenarios/{sid}/scene")
    assert r.status_code == 200, r.text
    assert r.headers["content-type"] == "application/json"
    body = ScenePublic.model_validate(r.json())
    assert body.synthetic and body.scenario.id == sid and body.lidar is not None
    xyz = np.frombuffer(base64.b64decode(body.lidar.xyz.b64), "<i2").reshape(-1, 3)
    assert xyz.shape[0] == body.lidar.n_points == body.lidar.scan_offsets[-1] > 1000
    assert sorted(p.planner for p in body.plans) == sorted(PLANNERS)
    for plan in body.plans:
        assert plan.path_stored and plan.hausdorff_pair is not None
        assert plan.hausdorff_pair.distance_m == pytest.approx(plan.hausdorff_m, abs=1e-9)
    assert body.people_truth is not None  # the generator's ground truth (items may be [])
    assert body.camera is not None and body.camera.url == f"/api/v1/scenarios/{sid}/camera"
    assert body.view3d_url == f"/api/v1/scenarios/{sid}/view3d.html"
    # A cap on points decimates every scan alike.
    capped = client.get(f"/scenarios/{sid}/scene", params={"max_points": 1000}).json()["lidar"]
    assert capped["n_points"] <= 1000 + capped["n_scans"] and capped["decimation"] > 1


def test_deferred_layers_and_their_urls(client: TestClient, env: SceneEnv) -> None:
    sid = env.scenario_ids[2]
    body = client.get(f"/scenarios/{sid}/scene").json()
    assert body["people_detected"]["status"] == "deferred"
    people = client.get(ROOT + body["people_detected"]["url"])
    assert people.status_code == 200 and people.json()["scenario_id"] == sid
    again = client.get(f"/scenarios/{sid}/scene").json()["people_detected"]
    assert again["status"] == "ready"  # cached by the request above
    assert [(p["x_m"], p["y_m"]) for p in again["items"]] == [
        (round(p["x_m"], 4), round(p["y_m"], 4)) for p in people.json()["items"]
    ]
    png = client.get(ROOT + body["costmap"]["url"])
    assert png.status_code == 200 and png.headers["content-type"] == "image/png"
    assert png.content.startswith(b"\x89PNG")
    assert png.headers["x-costmap-resolution-m"] == str(body["costmap"]["resolution_m"])
    inline = client.get(f"/scenarios/{sid}/scene", params={"costmap": "inline"}).json()
    assert inline["costmap"]["status"] == "ready"
    assert base64.b64decode(inline["costmap"]["png_data_url"].split(",", 1)[1]) == png.content
    computed = client.get(f"/scenarios/{env.scenario_ids[0]}/scene", params={"people": "compute"})
    assert computed.json()["people_detected"]["status"] == "ready"


def test_unknown_scenario_and_bad_parameters(client: TestClient) -> None:
    assert_error(client.get("/scenarios/987654/scene"), 404, "not_found")
    assert_error(client.get("/scenarios/987654/scene/people"), 404, "not_found")
    assert_error(client.get("/scenarios/987654/costmap.png"), 404, "not_found")
    assert_error(client.get("/scenarios/987654/view3d.html"), 404, "not_found")
    assert_error(
        client.get("/scenarios/1/scene", params={"max_points": 0}), 422, "validation_error"
    )
    assert_error(client.get("/scenarios/1/scene", params={"people": "x"}), 422, "validation_error")


def test_camera_frame_nearest_t(client: TestClient, env: SceneEnv) -> None:
    sid = env.scenario_ids[1]
    r = client.get(f"/scenarios/{sid}/camera")
    assert r.status_code == 200, r.text
    assert r.headers["content-type"] == "image/jpeg" and r.content.startswith(b"\xff\xd8")
    assert abs(float(r.headers["x-frame-dt-s"])) <= 0.5
    earlier = client.get(f"/scenarios/{sid}/camera", params={"dt": -1.5})
    assert earlier.status_code == 200
    assert int(earlier.headers["x-frame-t-ns"]) < int(r.headers["x-frame-t-ns"])
    by_bag = client.get(f"/bags/{env.camera_bag_id}/camera", params={"t": 3.0})
    assert by_bag.status_code == 200 and by_bag.content.startswith(b"\xff\xd8")


def test_camera_404s_say_why(client: TestClient, env: SceneEnv) -> None:
    err = assert_error(
        client.get(f"/bags/{env.no_camera_bag_id}/camera", params={"t": 1.0}), 404, "not_found"
    )
    assert err["detail"]["reason"] == "no_camera" and "no camera topic" in err["message"]
    err = assert_error(
        client.get(f"/bags/{env.camera_bag_id}/camera", params={"t": 1.0, "topic": "/nope"}),
        404,
        "not_found",
    )
    assert err["detail"]["reason"] == "unknown_topic"
    assert_error(client.get("/bags/987654/camera", params={"t": 1.0}), 404, "not_found")


def test_view3d_page(client: TestClient, env: SceneEnv) -> None:
    sid = env.scenario_ids[0]
    r = client.get(f"/scenarios/{sid}/view3d.html")
    assert r.status_code == 200 and r.headers["content-type"].startswith("text/html")
    names = embedded_node_names(r.text)
    assert {"/grid", "/demo", "/robot/body", "/goal", "/lidar/scan_00"} <= names
    assert {f"/plans/{p}" for p in PLANNERS} <= names
    assert client.get(f"/scenarios/{sid}/view3d.html").content == r.content  # from the cache


def test_live_view_needs_an_experimenter(
    client: TestClient, env: SceneEnv, tokens: dict[str, str]
) -> None:
    sid = env.scenario_ids[0]
    assert_error(client.post(f"/scenarios/{sid}/view3d/live"), 401, "unauthorized")
    assert_error(
        client.post(f"/scenarios/{sid}/view3d/live", headers=auth(tokens["viewer"])),
        403,
        "forbidden",
    )
    r = client.post(f"/scenarios/{sid}/view3d/live", headers=auth(tokens["experimenter"]))
    assert r.status_code == 200, r.text
    live = r.json()
    assert live["host"] == "127.0.0.1" and live["url"] == f"http://127.0.0.1:{live['port']}/"
    with socket.create_connection(("127.0.0.1", live["port"]), timeout=2):
        pass
    again = client.post(
        f"/scenarios/{env.scenario_ids[1]}/view3d/live", headers=auth(tokens["experimenter"])
    ).json()
    assert again["port"] == live["port"] and again["scenario_id"] == env.scenario_ids[1]
    stop = client.delete("/view3d/live", headers=auth(tokens["experimenter"]))
    assert stop.status_code == 204
    assert_error(
        client.delete("/view3d/live", headers=auth(tokens["experimenter"])), 404, "not_found"
    )
    with pytest.raises(OSError), socket.create_connection(("127.0.0.1", live["port"]), timeout=2):
        pass
