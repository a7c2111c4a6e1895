"""Nobody walks through walls, and the demonstrator never touches walls or people."""

from __future__ import annotations

import numpy as np
from sim_helpers import odom_track, read_topic

from server.sim.config import JACKAL, SPOT
from server.sim.geometry import min_distance_to_segments
from server.sim.scene import build_scene
from server.sim.situations import PERSON_R_M


def _check(bag, family, seed, odom_topic, robot):
    scene = build_scene(family, seed)
    odom = odom_track(bag, odom_topic)
    assert min_distance_to_segments(odom[:, 1:3], scene.segs).min() > robot.radius_m
    t0 = None
    n_people = 0
    for t_ns, m in read_topic(bag, "/sidewalk/people_gt"):
        t0 = t_ns if t0 is None else t0
        assert m.header.frame_id == "odom"
        if not m.people:
            continue
        xy = np.array([[p.position.x, p.position.y] for p in m.people])
        n_people = max(n_people, len(xy))
        assert min_distance_to_segments(xy, scene.segs).min() > PERSON_R_M[0]
        k = int(round((t_ns - t0) / 1e9 / 0.02))
        d = np.hypot(*(xy - odom[k, 1:3]).T)
        assert d.min() > robot.radius_m + PERSON_R_M[0]
        assert all(p.name.startswith("p") for p in m.people)
    return n_people


def test_campus_jackal_clearances(campus_jackal):
    assert _check(campus_jackal, "campus", 2, "/jackal_velocity_controller/odom", JACKAL) > 0


def test_lab_spot_clearances(lab_spot):
    _check(lab_spot, "lab", 1, "/odom", SPOT)
