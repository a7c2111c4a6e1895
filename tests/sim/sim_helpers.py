"""Helpers for the simulator tests (a module of its own so it never clashes with others)."""

from __future__ import annotations

from pathlib import Path

import numpy as np
from rosbags.highlevel import AnyReader


def read_topic(bag: Path, topic: str) -> list[tuple[int, object]]:
    """(record time ns, message) for every message on ``topic``."""
    with AnyReader([bag]) as reader:
        conns = [c for c in reader.connections if c.topic == topic]
        return [
            (t, reader.deserialize(raw, c.msgtype))
            for c, t, raw in reader.messages(connections=conns)
        ]


def odom_track(bag: Path, topic: str) -> np.ndarray:
    """Rows (t_s since first odometry, x, y, yaw, v_x, v_y, w) from an Odometry topic."""
    rows = []
    for _, m in read_topic(bag, topic):
        q = m.pose.pose.orientation
        yaw = np.arctan2(2 * (q.w * q.z + q.x * q.y), 1 - 2 * (q.y**2 + q.z**2))
        t = m.header.stamp.sec + m.header.stamp.nanosec * 1e-9
        tw = m.twist.twist
        rows.append(
            (
                t,
                m.pose.pose.position.x,
                m.pose.pose.position.y,
                yaw,
                tw.linear.x,
                tw.linear.y,
                tw.angular.z,
            )
        )
    a = np.array(rows)
    a[:, 0] -= a[0, 0]
    return a
