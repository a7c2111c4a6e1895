"""The simulated VLP-16 cloud has the velodyne driver's layout and plausible geometry."""

from __future__ import annotations

import numpy as np
from sim_helpers import read_topic

from server.sim.lidar import POINT_DTYPE


def _clouds(bag, every=10):
    return [m for _, m in read_topic(bag, "/velodyne_points")][::every]


def test_fields_layout(campus_jackal):
    m = _clouds(campus_jackal)[0]
    fields = [(f.name, f.offset, f.datatype, f.count) for f in m.fields]
    assert fields == [
        ("x", 0, 7, 1),
        ("y", 4, 7, 1),
        ("z", 8, 7, 1),
        ("intensity", 12, 7, 1),
        ("ring", 16, 4, 1),
        ("time", 18, 7, 1),
    ]
    assert (m.point_step, m.height, m.is_bigendian, m.is_dense) == (22, 1, False, True)
    assert m.row_step == 22 * m.width and len(m.data) == m.row_step
    assert m.header.frame_id == "velodyne"


def test_rings_elevations_ground_and_no_nans(campus_jackal, lab_spot):
    for bag, h in ((campus_jackal, 0.38), (lab_spot, 0.86)):
        for m in _clouds(bag):
            pts = np.frombuffer(m.data.tobytes(), dtype=POINT_DTYPE)
            xyz = np.stack([pts["x"], pts["y"], pts["z"]], axis=1).astype(float)
            assert np.isfinite(xyz).all() and np.isfinite(pts["intensity"]).all()
            assert 300 < len(pts) <= 16 * 180
            assert set(np.unique(pts["ring"])) <= set(range(16))
            r = np.linalg.norm(xyz, axis=1)
            assert r.min() >= 0.4 and r.max() <= 100.0
            elev = np.degrees(np.arctan2(xyz[:, 2], np.hypot(xyz[:, 0], xyz[:, 1])))
            assert np.max(np.abs(elev - (-15 + 2 * pts["ring"].astype(float)))) < 0.5
            # Downward rings see the ground plane at z ≈ -(sensor height above base_link),
            # and nothing is ever below it.
            low = pts["ring"] <= 3
            on_ground = np.abs(pts["z"][low] + h) < 0.05
            assert on_ground.sum() >= 20
            assert pts["z"].min() > -h - 0.05
            assert (pts["time"] >= 0).all() and (pts["time"] < 0.1).all()
            assert (pts["intensity"] >= 1).all() and (pts["intensity"] <= 255).all()
