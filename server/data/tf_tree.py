"""Static transforms from /tf_static and /tf, enough to express a LiDAR frame in base_link."""

from __future__ import annotations

from typing import Any

import numpy as np

from server.data.frames import homogeneous, rotation_from_quaternion, rotation_from_rpy
from server.data.topic_map import Extrinsics

# Frames that move with the robot's motion: transforms into them are not extrinsics.
WORLD_FRAMES = frozenset({"odom", "map", "world", "earth"})


def _strip(frame: str) -> str:
    return frame.lstrip("/")


class StaticTfTree:
    """parent <- child transforms between robot-fixed frames (first seen wins)."""

    def __init__(self) -> None:
        self._parent: dict[str, tuple[str, np.ndarray]] = {}

    def add_message(self, msg: Any) -> None:
        """Take the robot-fixed transforms from a tf2_msgs/TFMessage."""
        for tr in msg.transforms:
            parent, child = _strip(tr.header.frame_id), _strip(tr.child_frame_id)
            if parent in WORLD_FRAMES or child in WORLD_FRAMES or child in self._parent:
                continue
            t, q = tr.transform.translation, tr.transform.rotation
            T = homogeneous(rotation_from_quaternion(q.x, q.y, q.z, q.w), np.array([t.x, t.y, t.z]))
            self._parent[child] = (parent, T)

    def __len__(self) -> int:
        return len(self._parent)

    def lookup(self, target: str, source: str) -> np.ndarray | None:
        """(4, 4) T_target_source, or None when the tree does not connect them."""
        target, source = _strip(target), _strip(source)
        if target == source:
            return np.eye(4)

        # Walk both frames up to the root and meet at the first common ancestor.
        def to_ancestors(frame: str) -> dict[str, np.ndarray]:
            acc, result, f = np.eye(4), {frame: np.eye(4)}, frame
            seen = {frame}
            while f in self._parent:
                parent, T = self._parent[f]
                if parent in seen:
                    break
                acc = T @ acc
                result[parent] = acc
                seen.add(parent)
                f = parent
            return result

        up_source = to_ancestors(source)  # T_ancestor_source
        up_target = to_ancestors(target)  # T_ancestor_target
        for ancestor, T_anc_src in up_source.items():
            if ancestor in up_target:
                return np.linalg.inv(up_target[ancestor]) @ T_anc_src
        return None


def extrinsics_matrix(ext: Extrinsics) -> np.ndarray:
    """(4, 4) T_base_lidar of configured default extrinsics."""
    roll, pitch, yaw = np.deg2rad(ext.rpy_deg)
    return homogeneous(rotation_from_rpy(roll, pitch, yaw), np.asarray(ext.xyz_m, dtype=np.float64))
