"""The demonstrator drives like a careful tele-operator, not like a shortest-path planner."""

from __future__ import annotations

import numpy as np
import pytest

from server.sim.config import JACKAL
from server.sim.demonstrator import Demonstrator, DemonstratorParams, People, RobotState
from server.sim.route import route_from_nodes
from server.sim.scene import build_scene
from server.sim.social_force import Crowd, PedestrianScript, SocialForceParams

DT = 0.02


def _straight_route():
    """Campus seed 0: three nodes in a row along a horizontal walkway without doorways."""
    scene = build_scene("campus", 0)
    gate_edges = {g.edge for g in scene.gates}
    for j in range(1, scene.ny - 1):
        for i in range(scene.nx - 2):
            nodes = [(i, j), (i + 1, j), (i + 2, j)]
            edges = {(nodes[0], nodes[1]), (nodes[1], nodes[2])}
            if not edges & gate_edges:
                return scene, route_from_nodes(scene, nodes)
    pytest.fail(
        "campus scene 0 has no doorway-free straight stretch (the scene generator changed?)"
    )


def _drive(scene, route, scripts, seconds):
    lane = route.lane
    crowd = Crowd(scripts, SocialForceParams())
    demo = Demonstrator(route, JACKAL, JACKAL.v_cruise_mps, DemonstratorParams())
    t0 = lane.tangent[0]
    st = RobotState(*lane.xy[0], float(np.arctan2(t0[1], t0[0])))
    log = []
    for i in range(int(seconds / DT)):
        crowd.update_membership(st.s_m)
        act = np.flatnonzero(crowd.active)
        v, vy, w = demo.step(
            st, People(crowd.pos[act], crowd.vel[act], crowd.radius[act], crowd.standing[act]), DT
        )
        log.append(
            (
                st.s_m,
                st.l_m,
                v,
                st.x_m,
                st.y_m,
                np.hypot(*(crowd.pos[act] - [st.x_m, st.y_m]).T).min() if len(act) else 99,
            )
        )
        yaw_mid = st.yaw_rad + 0.5 * w * DT
        st.x_m += v * np.cos(yaw_mid) * DT
        st.y_m += v * np.sin(yaw_mid) * DT
        st.yaw_rad += w * DT
        st.v_mps, st.w_radps = v, w
        crowd.step(i * DT, DT, scene.segs, np.array([st.x_m, st.y_m]), JACKAL.radius_m)
    return np.array(log)


def test_open_walkway_keeps_right_of_centre_at_cruise_speed():
    scene, route = _straight_route()
    log = _drive(scene, route, [], 40.0)
    lane = route.lane
    s, l_m, v = log[:, 0], log[:, 1], log[:, 2]
    mid = (s > 5.0) & (s < lane.length_m - 5.0)
    offset = lane.centre_offset_m[lane.index(s[mid])]
    rel_centre = l_m[mid] - offset  # lateral position relative to the walkway centreline
    assert np.all(rel_centre < -0.3)
    assert np.all(np.abs(l_m[mid]) < 0.15)  # and on its own lane
    assert np.median(v[mid]) > 0.9 * JACKAL.v_cruise_mps


def test_yields_to_a_crossing_pedestrian():
    scene, route = _straight_route()
    node = next(f for f in route.features if f.kind == "node")
    c = np.asarray(node.centre_xy)
    d_in = np.asarray(node.dir_in, dtype=float)
    perp = np.array([-d_in[1], d_in[0]])
    v_p = 1.2
    walker = PedestrianScript(
        pid=1,
        situation=0,
        start_xy=tuple(c + perp * 12.0),
        waypoints=[tuple(c), tuple(c - perp * 12.0), tuple(c - perp * 24.0)],
        speed_mps=v_p,
        radius_m=0.25,
        trigger_s_m=node.s_m - 3.0 - 1.2 * 12.0 / v_p,
    )
    base = _drive(scene, route, [], 45.0)
    log = _drive(scene, route, [walker], 45.0)
    window = (log[:, 0] > node.s_m - 8.0) & (log[:, 0] < node.s_m)
    base_window = (base[:, 0] > node.s_m - 8.0) & (base[:, 0] < node.s_m)
    assert log[window, 2].min() < 0.5 * base[base_window, 2].min()
    assert log[:, 5].min() > JACKAL.radius_m + 0.25 + 0.3  # and it kept its distance
    assert log[-1, 0] > node.s_m + 5.0  # then went on


def test_goes_around_the_end_of_a_queue():
    scene, route = _straight_route()
    lane = route.lane
    s_q = 25.0
    k = int(lane.index(s_q))
    l_head = -(lane.bound_right_m[k] - 0.35)
    queue = [
        PedestrianScript(
            pid=q + 1,
            situation=0,
            start_xy=tuple(lane.point(s_q, l_head + 0.95 * q)),
            waypoints=[],
            speed_mps=0.0,
            radius_m=0.25,
            trigger_s_m=0.0,
            standing=True,
        )
        for q in range(3)
    ]
    l_end = l_head + 0.95 * 2
    log = _drive(scene, route, queue, 40.0)
    at_queue = np.abs(log[:, 0] - s_q) < 0.3
    assert at_queue.any()
    # Passes beyond the last person with about a metre to spare, never between people.
    assert np.all(log[at_queue, 1] > l_end + JACKAL.radius_m + 0.25 + 0.8)
    assert log[:, 5].min() > JACKAL.radius_m + 0.25 + 0.8
    assert log[-1, 0] > s_q + 10.0
