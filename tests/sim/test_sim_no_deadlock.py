"""The demonstrator waits for people, but never for ever, and keeps making progress.

Regression for the lab deadlocks: a crossing walker sent behind the lab's outer wall stood in
the Spot's corridor for good (``lab``/spot seed 4 id 96: 91 s stopped at an intersection), and
a blind-corner walker met the stopped Jackal head-on in a 2 m corridor, each waiting for the
other (``lab``/jackal seed 3 id 87: 48.6 s). Those two are the demo's exact configurations;
sensors are cheapened (they do not influence the driving).
"""

from __future__ import annotations

import numpy as np
import pytest
from sim_helpers import odom_track

from server.sim.config import ROBOTS
from server.sim.generate import generate

STOP_MPS = 0.05
MAX_STOP_S = 15.0

CASES = [  # family, robot, seed, first_id, seconds
    ("lab", "jackal", 3, 87, 150.0),
    ("lab", "spot", 4, 96, 150.0),
    ("lab", "jackal", 1, 1, 60.0),
    ("lab", "spot", 5, 2, 60.0),
    ("campus", "jackal", 1, 2, 60.0),
    ("campus", "spot", 2, 21, 60.0),
]


def _longest_stop_s(odom: np.ndarray) -> float:
    t, v = odom[:, 0], np.abs(odom[:, 4])
    best, start = 0.0, None
    for ti, vi in zip(t, v, strict=True):
        if vi < STOP_MPS:
            start = ti if start is None else start
            best = max(best, ti - start)
        else:
            start = None
    return best


@pytest.mark.parametrize(("family", "robot", "seed", "first_id", "seconds"), CASES)
def test_robot_never_waits_for_ever(tmp_path, family, robot, seed, first_id, seconds):
    bag = generate(
        tmp_path,
        family=family,
        robot=robot,
        bags=1,
        seconds=seconds,
        seed=seed,
        first_id=first_id,
        lidar_h_res_deg=6.0,
        camera=False,
    )[0]
    spec = ROBOTS[robot]
    odom = odom_track(bag, spec.odom_topic)
    assert _longest_stop_s(odom) < MAX_STOP_S
    travelled = float(np.hypot(*np.diff(odom[:, 1:3], axis=0).T).sum())
    assert travelled > 0.4 * spec.v_cruise_mps * seconds
