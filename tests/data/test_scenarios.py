"""The paper's scenario definition: 2 s history, first recorded pose >= 10 m, demonstration."""

from __future__ import annotations

import numpy as np

from server.data.frames import to_robot_frame
from server.data.scenarios import ScenarioParams, extract_scenarios

HZ = 10.0


def traj(xy: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    t_ns = (np.arange(len(xy)) * 1e9 / HZ).astype(np.int64) + 5_000_000_000
    poses = np.column_stack([xy, np.zeros(len(xy))])
    return t_ns, poses


def line(n: int, speed: float = 1.0) -> np.ndarray:
    return np.column_stack([np.arange(n) * speed / HZ, np.zeros(n)])


def test_goal_is_first_recorded_pose_at_least_10m() -> None:
    t_ns, poses = traj(line(300, speed=1.3))
    scen = extract_scenarios(t_ns, poses, ScenarioParams())
    assert scen
    for s in scen:
        d = np.linalg.norm(
            poses[s.odom_index + 1 : s.goal_index + 1, :2] - poses[s.odom_index, :2], axis=1
        )
        assert d[-1] >= 10.0
        assert (d[:-1] < 10.0).all()  # no earlier pose reached 10 m


def test_exactly_10m_counts() -> None:
    # Integer coordinates: the distance is exactly 10.0, which must count (>=, not >).
    xy = np.column_stack([np.arange(100, dtype=float), np.zeros(100)])
    t_ns, poses = traj(xy)
    for s in extract_scenarios(t_ns, poses, ScenarioParams()):
        assert s.goal_index - s.odom_index == 10


def test_history_and_stride() -> None:
    t_ns, poses = traj(line(400))
    scen = extract_scenarios(t_ns, poses, ScenarioParams(history_s=2.0, stride_s=0.5))
    t = (t_ns[[s.odom_index for s in scen]] - t_ns[0]) * 1e-9
    assert np.isclose(t[0], 2.0)
    np.testing.assert_allclose(np.diff(t), 0.5)
    assert [s.k for s in scen] == list(range(len(scen)))


def test_ends_before_10m_gives_no_scenario() -> None:
    t_ns, poses = traj(line(95))  # 9.4 m in all
    assert extract_scenarios(t_ns, poses, ScenarioParams(history_s=0.5)) == []


def test_tail_without_goal_is_dropped() -> None:
    t_ns, poses = traj(line(200))  # 19.9 m: scenarios only where 10 m remain
    scen = extract_scenarios(t_ns, poses, ScenarioParams())
    last = scen[-1]
    assert poses[-1, 0] - poses[last.odom_index, 0] >= 10.0
    assert poses[-1, 0] - (poses[last.odom_index, 0] + 0.5) < 10.0


def test_stop_then_go_waits_for_the_pose_10m_away() -> None:
    xy = np.concatenate([line(50), np.repeat(line(50)[-1:], 100, axis=0), line(150) + line(50)[-1]])
    t_ns, poses = traj(xy)
    scen = extract_scenarios(t_ns, poses, ScenarioParams())
    s = scen[0]  # at t = 2 s, x = 2 m; the robot stops at 4.9 m for 10 s
    assert np.linalg.norm(poses[s.goal_index, :2] - poses[s.odom_index, :2]) >= 10.0
    assert s.goal_index > 150  # the goal lies after the stop


def test_path_that_loops_back() -> None:
    # Out 8 m and back: no pose is ever 10 m from the start region until it heads out again.
    out = line(80)
    back = out[::-1]
    far = np.column_stack([np.zeros(200), -np.arange(200) / HZ])  # then 20 m along -y
    t_ns, poses = traj(np.concatenate([out, back, far]))
    scen = extract_scenarios(t_ns, poses, ScenarioParams(history_s=0.1, stride_s=1.0))
    first = scen[0]
    demo = poses[first.odom_index : first.goal_index + 1, :2]
    # The demonstration includes the whole loop out and back.
    assert demo[:, 0].max() > 7.5
    assert np.linalg.norm(demo[-1] - demo[0]) >= 10.0
    assert all(np.linalg.norm(p - demo[0]) < 10.0 for p in demo[1:-1])


def test_robot_frame_goal() -> None:
    pose = np.array([2.0, 1.0, np.pi / 2])
    g = to_robot_frame(np.array([[2.0, 11.0]]), pose)[0]
    np.testing.assert_allclose(g, [10.0, 0.0], atol=1e-12)
    g = to_robot_frame(np.array([[1.0, 1.0]]), pose)[0]
    np.testing.assert_allclose(g, [0.0, 1.0], atol=1e-12)  # left of a robot facing +y


def test_long_stop_searches_past_the_first_window() -> None:
    # A 300 s stop (3000 poses) between start and the 10 m pose.
    xy = np.concatenate(
        [line(30), np.repeat(line(30)[-1:], 3000, axis=0), line(200) + line(30)[-1]]
    )
    t_ns, poses = traj(xy)
    scen = extract_scenarios(t_ns, poses, ScenarioParams(history_s=0.1, stride_s=1.0))
    s = scen[0]
    assert s.goal_index > 3030
    d = np.linalg.norm(
        poses[s.odom_index + 1 : s.goal_index + 1, :2] - poses[s.odom_index, :2], axis=1
    )
    assert d[-1] >= 10.0 and (d[:-1] < 10.0).all()
    # Same answer as a plain search.
    for sc in scen:
        dd = np.linalg.norm(poses[sc.odom_index + 1 :, :2] - poses[sc.odom_index, :2], axis=1)
        assert sc.goal_index == sc.odom_index + 1 + int(np.argmax(dd >= 10.0))
