"""A direct reader of ROS1 ``nav_msgs/Odometry`` bytes.

Odometry dominates the message count of a bag (50–100 Hz); a generic deserialiser builds
two 36-element covariance arrays per message that ingestion never reads. The ROS1 wire layout
of this md5 is fixed, so the few fields needed are unpacked directly; any other md5 goes
through the generic deserialiser.
"""

from __future__ import annotations

import math
import struct

ODOMETRY_MD5 = "cd5e73d190d741a2f92e81eda573aca7"
_U32 = struct.Struct("<I")
_STAMP = struct.Struct("<II")  # header: seq (u32) is first, then stamp sec, nsec
_POSE = struct.Struct("<7d")  # position x y z, orientation x y z w
_TWIST = struct.Struct("<6d")  # linear x y z, angular x y z
_COV = 36 * 8


def parse_odometry(raw: bytes | memoryview) -> tuple[int, float, float, float, float, float]:
    """(stamp_ns, x, y, yaw, v, omega) from one serialised Odometry message."""
    sec, nsec = _STAMP.unpack_from(raw, 4)
    off = 12
    (n,) = _U32.unpack_from(raw, off)  # header.frame_id
    off += 4 + n
    (n,) = _U32.unpack_from(raw, off)  # child_frame_id
    off += 4 + n
    x, y, _z, qx, qy, qz, qw = _POSE.unpack_from(raw, off)
    off += _POSE.size + _COV
    vx, _vy, _vz, _wx, _wy, wz = _TWIST.unpack_from(raw, off)
    yaw = math.atan2(2.0 * (qw * qz + qx * qy), 1.0 - 2.0 * (qy * qy + qz * qz))
    return sec * 1_000_000_000 + nsec, x, y, yaw, vx, wz
