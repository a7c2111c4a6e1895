"""The 3-D scene builder against a real viser scene (no browser)."""

from __future__ import annotations

from collections.abc import Iterator

import numpy as np
import pytest

from server.viz import scene3d
from server.viz.layers import detected_people, with_people
from server.viz.scene_payload import load_scene
from tests.utils.scenes import PLANNERS, SceneEnv


@pytest.fixture(scope="module")
def server() -> Iterator[object]:
    import viser

    s = viser.ViserServer(host="127.0.0.1", port=0, verbose=False)
    yield s
    s.stop()


def test_scene_holds_the_expected_nodes(env: SceneEnv, server) -> None:  # noqa: ANN001
    sid = env.scenario_ids[1]
    data = with_people(
        load_scene(env.engine, env.home, sid), detected_people(env.engine, env.home, sid)
    )
    server.scene.reset()
    nodes = scene3d.draw_scenario(server.scene, data)
    expected = ["/grid", "/demo", "/robot", "/robot/body", "/robot/heading", "/goal"]
    expected += [f"/plans/{p}" for p in PLANNERS] + [f"/plans/{p}/hausdorff" for p in PLANNERS]
    expected += [f"/lidar/scan_{i:02d}" for i in range(data.scan_offsets.shape[0] - 1)]
    assert data.people_truth is not None
    expected += [f"/people/truth/{n}" for n in data.people_truth.names]
    expected += [f"/people/detected/p{i}" for i in range(data.people_detected.xy_m.shape[0])]
    for name in expected:
        assert server.scene.get_handle_by_name(name) is not None, name
    assert set(expected) <= set(nodes.all)
    assert sorted(nodes.plans) == sorted(PLANNERS)
    assert len(nodes.scans) == data.scan_offsets.shape[0] - 1 >= 10


def test_time_and_planner_controls_toggle_visibility(env: SceneEnv, server) -> None:  # noqa: ANN001
    data = load_scene(env.engine, env.home, env.scenario_ids[1])
    server.scene.reset()
    nodes = scene3d.draw_scenario(server.scene, data)
    scene3d.show_until(server.scene, nodes, -1.0)
    shown = [server.scene.get_handle_by_name(n).visible for n in nodes.scans]
    assert shown == [dt <= -1.0 + 1e-9 for dt in nodes.scan_dt_s]
    assert any(shown) and not all(shown)
    scene3d.show_plans(server.scene, nodes, {"move_base"})
    assert server.scene.get_handle_by_name("/plans/move_base").visible
    assert not server.scene.get_handle_by_name("/plans/straight_line").visible


def test_height_colours_follow_the_ramp() -> None:
    rgb = scene3d.height_colours(np.array([-5.0, scene3d.Z_RANGE_M[0], scene3d.Z_RANGE_M[1], 9.0]))
    assert rgb.dtype == np.uint8
    assert rgb[0].tolist() == rgb[1].tolist() == [68, 1, 84]  # clipped at the low end
    assert rgb[2].tolist() == rgb[3].tolist() == [253, 231, 37]


def test_extent_covers_robot_demo_and_plans(env: SceneEnv) -> None:
    data = load_scene(env.engine, env.home, env.scenario_ids[0])
    x0, x1, y0, y1 = scene3d.scene_extent(data, margin_m=1.0)
    for xy in [data.demo_xy_m, *[p.path_xy_m for p in data.plans], np.zeros((1, 2))]:
        assert (xy[:, 0] >= x0).all() and (xy[:, 0] <= x1).all()
        assert (xy[:, 1] >= y0).all() and (xy[:, 1] <= y1).all()
