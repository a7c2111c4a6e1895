"""The direct Odometry reader gives what the generic deserialiser gives."""

from __future__ import annotations

import math

import numpy as np
import pytest

from server.data.odometry_wire import ODOMETRY_MD5, parse_odometry
from tests.utils.bags import TS, header, odometry


@pytest.mark.parametrize("frame", ["odom", "", "a_much_longer_frame_name/odom"])
def test_matches_rosbags(frame: str) -> None:
    msg = odometry(1_700_000_123_456_789_012, 3.5, -2.25, 2.9, v=1.2, w=-0.4)
    msg.header = header(1_700_000_123_456_789_012, frame, seq=77)
    msg.child_frame_id = frame + "_child"
    msg.pose.covariance = np.arange(36, dtype=np.float64)
    raw = TS.serialize_ros1(msg, "nav_msgs/msg/Odometry")
    t, x, y, yaw, v, w = parse_odometry(raw)
    back = TS.deserialize_ros1(raw, "nav_msgs/msg/Odometry")
    assert t == back.header.stamp.sec * 1_000_000_000 + back.header.stamp.nanosec
    assert (x, y, v, w) == (3.5, -2.25, 1.2, -0.4)
    assert yaw == pytest.approx(2.9, abs=1e-12)
    assert math.isfinite(yaw)


def test_md5_is_the_ros1_one() -> None:
    assert TS.generate_msgdef("nav_msgs/msg/Odometry")[1] == ODOMETRY_MD5
