"""Rigid transforms in the plane and in 3-D, REP 103 (x forward, y left, z up).

Naming: ``T_a_b`` maps coordinates in frame b into frame a; poses are ``(x, y, yaw)`` in metres
and radians.
"""

from __future__ import annotations

import numpy as np


def yaw_from_quaternion(
    qx: np.ndarray, qy: np.ndarray, qz: np.ndarray, qw: np.ndarray
) -> np.ndarray:
    """Yaw (rad) of quaternions (any shape)."""
    return np.arctan2(2.0 * (qw * qz + qx * qy), 1.0 - 2.0 * (qy * qy + qz * qz))


def rotation_from_quaternion(qx: float, qy: float, qz: float, qw: float) -> np.ndarray:
    """(3, 3) rotation matrix of a (normalised here) quaternion."""
    q = np.array([qx, qy, qz, qw], dtype=np.float64)
    norm = np.linalg.norm(q)
    if norm == 0.0:
        return np.eye(3)
    x, y, z, w = q / norm
    return np.array(
        [
            [1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
            [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
            [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)],
        ]
    )


def rotation_from_rpy(roll: float, pitch: float, yaw: float) -> np.ndarray:
    """(3, 3) rotation R = Rz(yaw) Ry(pitch) Rx(roll), radians (the ROS/URDF convention)."""
    cr, sr, cp, sp, cy, sy = (
        np.cos(roll),
        np.sin(roll),
        np.cos(pitch),
        np.sin(pitch),
        np.cos(yaw),
        np.sin(yaw),
    )
    return np.array(
        [
            [cy * cp, cy * sp * sr - sy * cr, cy * sp * cr + sy * sr],
            [sy * cp, sy * sp * sr + cy * cr, sy * sp * cr - cy * sr],
            [-sp, cp * sr, cp * cr],
        ]
    )


def homogeneous(rotation: np.ndarray, translation: np.ndarray) -> np.ndarray:
    """(4, 4) transform from a rotation and a translation."""
    T = np.eye(4)
    T[:3, :3] = rotation
    T[:3, 3] = translation
    return T


def se2_matrix(pose: np.ndarray) -> np.ndarray:
    """(..., 3, 3) homogeneous matrices of (..., 3) poses (x, y, yaw): T_parent_child."""
    pose = np.asarray(pose, dtype=np.float64)
    c, s = np.cos(pose[..., 2]), np.sin(pose[..., 2])
    T = np.zeros((*pose.shape[:-1], 3, 3))
    T[..., 0, 0], T[..., 0, 1], T[..., 0, 2] = c, -s, pose[..., 0]
    T[..., 1, 0], T[..., 1, 1], T[..., 1, 2] = s, c, pose[..., 1]
    T[..., 2, 2] = 1.0
    return T


def to_robot_frame(xy_odom: np.ndarray, pose_odom: np.ndarray) -> np.ndarray:
    """Points (N, 2) in odom -> the robot frame at ``pose_odom`` (x, y, yaw)."""
    c, s = np.cos(pose_odom[2]), np.sin(pose_odom[2])
    d = np.asarray(xy_odom, dtype=np.float64) - pose_odom[:2]
    return np.stack([c * d[..., 0] + s * d[..., 1], -s * d[..., 0] + c * d[..., 1]], axis=-1)


def to_odom_frame(xy_robot: np.ndarray, pose_odom: np.ndarray) -> np.ndarray:
    """Points (N, 2) in the robot frame at ``pose_odom`` -> odom."""
    c, s = np.cos(pose_odom[2]), np.sin(pose_odom[2])
    p = np.asarray(xy_robot, dtype=np.float64)
    return np.stack(
        [
            c * p[..., 0] - s * p[..., 1] + pose_odom[0],
            s * p[..., 0] + c * p[..., 1] + pose_odom[1],
        ],
        axis=-1,
    )


def poses_to_robot_frame(poses_odom: np.ndarray, pose_odom: np.ndarray) -> np.ndarray:
    """Poses (N, 3) in odom -> the robot frame at ``pose_odom``; yaw wrapped to (-pi, pi]."""
    xy = to_robot_frame(poses_odom[:, :2], pose_odom)
    yaw = np.angle(np.exp(1j * (poses_odom[:, 2] - pose_odom[2])))
    return np.column_stack([xy, yaw])


def interpolate_poses(t_query_ns: np.ndarray, t_ns: np.ndarray, poses: np.ndarray) -> np.ndarray:
    """Poses (x, y, yaw) at query times by linear interpolation (yaw unwrapped first).

    Used for where the robot was when a scan was taken; never for goals or demonstrations,
    which use recorded poses only.
    """
    tq = np.asarray(t_query_ns, dtype=np.float64)
    tt = t_ns.astype(np.float64)
    yaw = np.unwrap(poses[:, 2])
    out = np.column_stack(
        [np.interp(tq, tt, poses[:, 0]), np.interp(tq, tt, poses[:, 1]), np.interp(tq, tt, yaw)]
    )
    out[:, 2] = np.angle(np.exp(1j * out[:, 2]))
    return out
