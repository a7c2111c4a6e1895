"""BEV tensors, state vectors and waypoint targets on hand-made scenarios."""

from __future__ import annotations

import numpy as np
import pytest

from server.data.scenarios import Scenario
from server.learn.bev import (
    BEVConfig,
    bev_from_points,
    demo_waypoints,
    scan_slices,
    scenario_bev,
    scenario_state,
    straight_line_waypoints,
)


def scenario(
    scans: list[np.ndarray], scan_dt_s: list[float], odom: np.ndarray | None = None
) -> Scenario:
    demo = np.column_stack([np.linspace(0.0, 10.0, 101), np.zeros(101)])
    return Scenario(
        id=None,
        bag_id=None,
        robot="jackal",
        t_s=2.0,
        t_ns=0,
        pose_odom=np.zeros(3),
        goal_odom=np.array([10.0, 0.0]),
        goal_robot=np.array([10.0, 0.0]),
        demo_robot=demo,
        odom_history_robot=odom if odom is not None else np.zeros((0, 5)),
        scans_robot=tuple(np.asarray(s, dtype=np.float32) for s in scans),
        scan_dt_s=np.asarray(scan_dt_s),
        has_lidar=True,
        history_s=2.0,
    )


def test_default_window_is_128_square() -> None:
    cfg = BEVConfig()
    assert cfg.shape == (5, 128, 128)
    assert cfg.state_dim == 2 + 3 * 4


def test_point_lands_in_its_cell_slice_and_height() -> None:
    cfg = BEVConfig()
    old = [[1.05, -0.25, 0.5, 9.0], [1.05, -0.25, 1.2, 9.0]]  # two heights in one cell
    new = [
        [7.33, 3.01, 0.30, 1.0],
        [4.0, 0.0, 0.01, 1.0],  # ground: below z_min_m
        [4.0, 0.0, 2.5, 1.0],  # above z_max_m
        [11.0, 0.0, 0.5, 1.0],  # ahead of the window
        [-3.0, 0.0, 0.5, 1.0],  # behind it
    ]
    bev = scenario_bev(scenario([old, new], [-1.9, -0.1]), cfg)
    assert bev.dtype == np.uint8 and bev.shape == cfg.shape
    # x = 1.05 -> floor(3.85 / 0.1) = 38; y = -0.25 -> floor(6.15 / 0.1) = 61 (slice 0, oldest).
    # x = 7.33 -> floor(10.13 / 0.1) = 101; y = 3.01 -> floor(9.41 / 0.1) = 94 (slice 3).
    assert bev[0, 38, 61] == 255 and bev[3, 101, 94] == 255
    assert np.count_nonzero(bev[:4]) == 2  # filtered points left no trace
    assert bev[1].sum() == 0 and bev[2].sum() == 0
    # Height channel: max of both points in the cell, quantised over (0.05, 2.0] m to 1..255.
    assert bev[4, 38, 61] == np.ceil((1.2 - 0.05) / 1.95 * 255)
    assert bev[4, 101, 94] == np.ceil((0.30 - 0.05) / 1.95 * 255)
    assert np.count_nonzero(bev[4]) == 2


def test_vectorised_bev_matches_a_point_by_point_loop() -> None:
    cfg = BEVConfig(resolution_m=0.25, n_slices=3)
    rng = np.random.default_rng(1)
    pts = np.column_stack(
        [rng.uniform(-4, 12, 3000), rng.uniform(-8, 8, 3000), rng.uniform(-0.2, 2.4, 3000)]
    )
    slices = rng.integers(0, 3, 3000)
    fast = bev_from_points(pts, slices, cfg)
    slow = np.zeros(cfg.shape, dtype=np.uint8)
    _, nx, ny = cfg.shape
    for (x, y, z), s in zip(pts, slices, strict=True):
        i = int(np.floor((x - cfg.x_min_m) / cfg.resolution_m))
        j = int(np.floor((y - cfg.y_min_m) / cfg.resolution_m))
        if 0 <= i < nx and 0 <= j < ny and cfg.z_min_m < z <= cfg.z_max_m:
            slow[s, i, j] = 255
            q = max(1, min(255, int(np.ceil((z - cfg.z_min_m) / 1.95 * 255))))
            slow[3, i, j] = max(slow[3, i, j], q)
    np.testing.assert_array_equal(fast, slow)


def test_scan_slices_are_half_seconds_newest_last() -> None:
    idx = scan_slices(np.array([-2.0, -1.51, -1.49, -0.51, -0.49, 0.0, -3.0]), BEVConfig())
    assert idx.tolist() == [0, 0, 1, 2, 3, 3, 0]


def test_state_holds_goal_and_interpolated_odometry() -> None:
    t = np.linspace(-2.0, 0.0, 41)
    odom = np.column_stack([t, 1.5 * t, 0.1 * t, np.zeros_like(t), np.full_like(t, 1.5)])
    state = scenario_state(scenario([], [], odom), BEVConfig(odom_history_n=3))
    assert state.dtype == np.float32 and state.shape == (2 + 9,)
    np.testing.assert_allclose(state[:2], [10.0, 0.0])
    # Samples at t = -2, -1, 0 s: (x, y, v) = (1.5 t, 0.1 t, 1.5).
    expect = [[-3.0, -0.2, 1.5], [-1.5, -0.1, 1.5], [0.0, 0.0, 1.5]]
    np.testing.assert_allclose(state[2:].reshape(3, 3), expect, atol=1e-6)


def test_no_lidar_gives_an_empty_bev() -> None:
    assert scenario_bev(scenario([], []), BEVConfig()).sum() == 0


@pytest.mark.parametrize("k", [4, 16])
def test_target_is_the_demo_by_arc_length_without_the_origin(k: int) -> None:
    # An L-shaped demo: 6 m forward then 4 m left, sampled unevenly.
    demo = np.array([[0, 0], [1, 0], [6, 0], [6, 1], [6, 4]], dtype=np.float64)
    w = demo_waypoints(demo, k)
    assert w.shape == (k, 2) and w.dtype == np.float32
    step = 10.0 / k
    s = step * np.arange(1, k + 1)
    expect = np.column_stack([np.minimum(s, 6.0), np.maximum(s - 6.0, 0.0)])
    np.testing.assert_allclose(w, expect, atol=1e-5)
    line = straight_line_waypoints(np.array([8.0, -2.0]), k)
    np.testing.assert_allclose(line[-1], [8.0, -2.0])
    np.testing.assert_allclose(line[0], [8.0 / k, -2.0 / k], rtol=1e-6)
