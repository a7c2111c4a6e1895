"""The scene payload of a generated scenario: LiDAR, people, plans, Hausdorff pairs, JSON."""

from __future__ import annotations

import base64
import json

import numpy as np
import pytest
from sqlmodel import Session, select

from server.data.queries import load_scenario
from server.db.models import Bag, PlannerConfig, Score
from server.viz.scene_payload import (
    SceneError,
    load_scene,
    open_arrays,
    payload_bytes,
    payload_dict,
)
from server.viz.schema import ScenePublic
from tests.utils.scenes import PLANNERS, SceneEnv


def url_for(kind: str, sid: int) -> str:
    return f"/test/{kind}/{sid}"


def decode(arr: dict) -> np.ndarray:
    dtype = {"float32": "<f4", "int16": "<i2"}[arr["dtype"]]
    out = np.frombuffer(base64.b64decode(arr["b64"]), dtype=dtype).reshape(arr["shape"])
    return out * arr["scale_m"] if "scale_m" in arr else out


@pytest.fixture(scope="module")
def sid(env: SceneEnv) -> int:
    return env.scenario_ids[len(env.scenario_ids) // 2]


def test_lidar_window_is_build_scenarios(env: SceneEnv, sid: int) -> None:
    data = load_scene(env.engine, env.home, sid)
    sc = load_scenario(env.engine, sid)
    expected = np.concatenate([p[:, :3] for p in sc.scans_robot])
    assert data.decimation == 1 and data.points_xyz_m.shape == expected.shape
    np.testing.assert_allclose(data.points_xyz_m, expected, atol=1e-5)
    assert data.scan_offsets.tolist() == [0, *np.cumsum([len(p) for p in sc.scans_robot])]
    np.testing.assert_allclose(data.scan_dt_s, sc.scan_dt_s)
    np.testing.assert_array_equal(data.demo_xy_m, sc.demo_robot)
    np.testing.assert_array_equal(data.goal_xy_m, sc.goal_robot)
    np.testing.assert_allclose(data.odom_history, sc.odom_history_robot[:, :4])


def test_decimation_keeps_every_kth_point_of_each_scan(env: SceneEnv, sid: int) -> None:
    full = load_scene(env.engine, env.home, sid)
    cap = full.points_xyz_m.shape[0] // 3
    small = load_scene(env.engine, env.home, sid, max_points=cap)
    k = small.decimation
    assert k == -(-full.points_xyz_m.shape[0] // cap)  # ceil(N / cap)
    assert small.points_xyz_m.shape[0] <= cap + full.scan_offsets.shape[0]
    assert small.n_points_window == full.points_xyz_m.shape[0]
    for s in range(full.scan_offsets.shape[0] - 1):
        whole = full.points_xyz_m[full.scan_offsets[s] : full.scan_offsets[s + 1]]
        kept = small.points_xyz_m[small.scan_offsets[s] : small.scan_offsets[s + 1]]
        np.testing.assert_array_equal(kept, whole[::k])


def test_plans_carry_stored_paths_and_their_hausdorff_pairs(env: SceneEnv, sid: int) -> None:
    data = load_scene(env.engine, env.home, sid)
    with Session(env.engine) as s:
        stored = {
            pc.planner: score
            for score, pc in s.exec(
                select(Score, PlannerConfig).join(PlannerConfig).where(Score.scenario_id == sid)
            ).all()
        }
    assert sorted(p.planner for p in data.plans) == sorted(PLANNERS)
    for plan in data.plans:
        score = stored[plan.planner]
        assert plan.hausdorff_m == score.hausdorff and plan.label == plan.planner
        assert plan.path_xy_m is not None and plan.path_xy_m.shape == (score.n_path, 2)
        assert plan.pair is not None
        assert abs(plan.pair.distance_m - score.hausdorff) <= 1e-9
        gap = np.subtract(plan.pair.xy_a, plan.pair.xy_b)
        assert abs(float(np.hypot(*gap)) - score.hausdorff) <= 1e-9
        assert tuple(plan.path_xy_m[plan.pair.index_a]) == plan.pair.xy_a
        assert tuple(data.demo_xy_m[plan.pair.index_b]) == plan.pair.xy_b


def test_ground_truth_people_are_the_simulators(env: SceneEnv, sid: int) -> None:
    from server.data.frames import to_robot_frame

    data = load_scene(env.engine, env.home, sid)
    with Session(env.engine) as s:
        bag = s.get(Bag, env.camera_bag_id)
        assert bag is not None and data.bag_id == bag.id
    arrays = open_arrays(env.home / bag.arrays_dir)
    names, xyv = arrays.people_at(data.t_ns)
    assert data.people_truth is not None and data.people_truth.names == tuple(names)
    assert len(names) > 0, "the generated campus has people around"
    np.testing.assert_allclose(data.people_truth.xy_m, to_robot_frame(xyv[:, :2], data.pose_odom))
    speed = np.hypot(*data.people_truth.v_mps.T)
    np.testing.assert_allclose(speed, np.hypot(xyv[:, 2], xyv[:, 3]), rtol=1e-5)
    assert data.people_detected is None  # not computed by the payload


def test_payload_json_round_trips_the_layers(env: SceneEnv, sid: int) -> None:
    data = load_scene(env.engine, env.home, sid)
    body = json.loads(payload_bytes(payload_dict(data, url_for=url_for)))
    ScenePublic.model_validate(body)
    assert body["format"] == "sidewalk.scene.v1" and body["synthetic"] is True
    lidar = body["lidar"]
    xyz = decode(lidar["xyz"])
    assert lidar["n_points"] == xyz.shape[0] == data.points_xyz_m.shape[0]
    assert np.abs(xyz - data.points_xyz_m).max() <= 0.005 + 1e-6  # int16 cm
    assert lidar["scan_offsets"] == data.scan_offsets.tolist()
    np.testing.assert_allclose(decode(body["demo_xy"]), data.demo_xy_m, atol=1e-5)
    for plan, p in zip(body["plans"], data.plans, strict=True):
        np.testing.assert_allclose(decode(plan["path_xy"]), p.path_xy_m, atol=1e-5)
        pair = plan["hausdorff_pair"]
        assert np.hypot(*np.subtract(pair["path_xy_m"], pair["demo_xy_m"])) == pytest.approx(
            plan["hausdorff_m"], abs=1e-9
        )
    assert len(body["people_truth"]["items"]) == len(data.people_truth.names)
    assert body["people_detected"] == {
        "status": "deferred",
        "url": f"/test/people/{sid}",
        "items": None,
    }
    assert body["costmap"]["status"] == "deferred"
    assert body["camera"]["topics"] and body["camera"]["url"] == f"/test/camera/{sid}"


def test_unknown_scenario_is_named(env: SceneEnv) -> None:
    with pytest.raises(SceneError, match="no scenario with id 987654"):
        load_scene(env.engine, env.home, 987654)


def test_payload_bytes_is_plain_json_of_the_payload(env: SceneEnv, sid: int) -> None:
    payload = payload_dict(load_scene(env.engine, env.home, sid), url_for=url_for)
    assert json.loads(payload_bytes(payload)) == json.loads(json.dumps(payload))


def test_quantisation_rounds_and_drops_points_out_of_int16_range() -> None:
    from server.viz.scene_payload import quantise_points

    pts = np.array(
        [[1.234, -0.005, 0.3], [400.0, 0.0, 0.0], [2.0, 2.0, 2.0], [0.0, -327.68, 0.0]],
        dtype=np.float32,
    )
    q, offsets = quantise_points(pts, np.array([0, 2, 4]))
    assert q.dtype == np.int16 and q.tolist() == [[123, 0, 30], [200, 200, 200]]
    assert offsets.tolist() == [0, 1, 2]
