"""The live viewer: a loopback viser server with time, planner and scenario controls."""

from __future__ import annotations

import socket

import pytest

from server.viz.live3d import LiveViewer, describe, neighbour
from tests.utils.scenes import PLANNERS, SceneEnv


def test_neighbours_follow_the_bag_order(env: SceneEnv) -> None:
    ids = env.scenario_ids
    assert neighbour(env.engine, ids[0], 1) == ids[1]
    assert neighbour(env.engine, ids[1], -1) == ids[0]
    assert neighbour(env.engine, ids[0], -1) is None  # first of its dataset
    assert neighbour(env.engine, ids[-1], 1) is None  # the other bag is another dataset


def test_live_viewer_starts_steps_and_stops(env: SceneEnv) -> None:
    viewer = LiveViewer(env.engine, env.home, host="127.0.0.1", port=0)
    try:
        port = viewer.port
        assert viewer.url == f"http://127.0.0.1:{port}/"
        with socket.create_connection(("127.0.0.1", port), timeout=2):
            pass
        data = viewer.show(env.scenario_ids[0])
        assert sorted(viewer.nodes.plans) == sorted(PLANNERS)
        assert sorted(viewer._checks) == sorted(PLANNERS)
        assert viewer._info.content == describe(data)
        assert "SYNTHETIC" in viewer._info.content
        # The time slider hides the scans taken after it.
        viewer._time.value = -1.0
        scene = viewer.server.scene
        shown = [scene.get_handle_by_name(n).visible for n in viewer.nodes.scans]
        assert any(shown) and not all(shown)
        # Unticking a planner hides its path.
        viewer._checks["move_base"].value = False
        assert not scene.get_handle_by_name("/plans/move_base").visible
        assert scene.get_handle_by_name("/plans/straight_line").visible
        assert viewer.step(1) == env.scenario_ids[1] and viewer.scenario_id == env.scenario_ids[1]
        assert sorted(viewer._checks) == sorted(PLANNERS)  # rebuilt, not duplicated
        assert viewer.step(-1) == env.scenario_ids[0]
        assert viewer.step(-1) is None and "no previous" in viewer._status.content
    finally:
        viewer.stop()
    with pytest.raises(OSError), socket.create_connection(("127.0.0.1", port), timeout=2):
        pass
