"""ROS1 bag output with SCAND's topics and genuine ROS1 message definitions/md5s.

Uses ``rosbags`` (0.11) with the ``ROS1_NOETIC`` typestore, so connections carry the same
md5s a ROS1 recorder writes (Odometry ``cd5e73d1…``, PointCloud2 ``1158d486…``). Types missing
from that store are registered from their real ROS1 definitions: ``tf2_msgs/TFMessage`` and
``people_msgs/Person`` / ``People`` (the latter only for the synthetic ground-truth topic).

Record time of every message = its header stamp. Chunks are LZ4-compressed, which keeps
point-cloud-heavy bags small while staying fast and byte-deterministic.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np
from rosbags.interfaces import Connection
from rosbags.rosbag1 import Writer
from rosbags.typesys import Stores, get_types_from_msg, get_typestore
from rosbags.typesys.store import Typestore

from server.sim.config import RobotSpec

TOPIC_LIDAR = "/velodyne_points"
TOPIC_TF = "/tf"
TOPIC_TF_STATIC = "/tf_static"
TOPIC_PEOPLE = "/sidewalk/people_gt"
TOPIC_SYNTHETIC = "/sidewalk/synthetic"

FRAME_ODOM = "odom"
FRAME_BASE = "base_link"
FRAME_LIDAR = "velodyne"
FRAME_CAMERA = "camera"

TFMESSAGE_DEF = "geometry_msgs/TransformStamped[] transforms\n"
PERSON_DEF = (
    "string name\n"
    "geometry_msgs/Point position\n"
    "geometry_msgs/Point velocity\n"
    "float64 reliability\n"
    "string[] tagnames\n"
    "string[] tags\n"
)
PEOPLE_DEF = "std_msgs/Header header\npeople_msgs/Person[] people\n"

# Planar robot: z, roll and pitch are not estimated (huge variance, as wheel odometry does).
ODOM_POSE_COV = np.diag([1e-3, 1e-3, 1e6, 1e6, 1e6, 1e-3]).ravel()
ODOM_TWIST_COV = np.diag([1e-3, 1e-3, 1e6, 1e6, 1e6, 1e-3]).ravel()


def make_typestore() -> Typestore:
    ts = get_typestore(Stores.ROS1_NOETIC)
    types = {}
    types.update(get_types_from_msg(TFMESSAGE_DEF, "tf2_msgs/msg/TFMessage"))
    types.update(get_types_from_msg(PERSON_DEF, "people_msgs/msg/Person"))
    types.update(get_types_from_msg(PEOPLE_DEF, "people_msgs/msg/People"))
    ts.register(types)
    return ts


def yaw_quaternion(yaw_rad: float) -> tuple[float, float, float, float]:
    """(x, y, z, w) of a rotation about +z."""
    return 0.0, 0.0, float(np.sin(yaw_rad / 2)), float(np.cos(yaw_rad / 2))


class SimBagWriter:
    """Writes one synthetic SCAND-style bag; use as a context manager."""

    def __init__(self, path: Path, robot: RobotSpec, camera: bool) -> None:
        self.path, self.robot, self.camera = path, robot, camera
        self.ts = make_typestore()
        # Message classes by type name; generated at run time, so typed loosely.
        self.T: dict[str, Any] = dict(self.ts.types)
        self.writer = Writer(path)
        self.writer.set_compression(Writer.CompressionFormat.LZ4)
        self.seq: dict[str, int] = {}
        self.conns: dict[str, Connection] = {}

    def __enter__(self) -> SimBagWriter:
        self.writer.open()
        topics = [
            (self.robot.odom_topic, "nav_msgs/msg/Odometry"),
            (TOPIC_TF, "tf2_msgs/msg/TFMessage"),
            (TOPIC_TF_STATIC, "tf2_msgs/msg/TFMessage"),
            (self.robot.joy_topic, "sensor_msgs/msg/Joy"),
            (TOPIC_LIDAR, "sensor_msgs/msg/PointCloud2"),
            (TOPIC_PEOPLE, "people_msgs/msg/People"),
            (TOPIC_SYNTHETIC, "std_msgs/msg/String"),
        ]
        if self.camera:
            topics.append((self.robot.camera_topic, "sensor_msgs/msg/CompressedImage"))
        for topic, msgtype in topics:
            latching = 1 if topic in (TOPIC_TF_STATIC, TOPIC_SYNTHETIC) else None
            self.conns[topic] = self.writer.add_connection(
                topic, msgtype, typestore=self.ts, callerid="/sidewalk_sim", latching=latching
            )
        return self

    def __exit__(self, *exc: object) -> None:
        self.writer.close()

    # --- helpers -----------------------------------------------------------------------
    def _header(self, topic: str, t_ns: int, frame_id: str):
        seq = self.seq.get(topic, 0)
        self.seq[topic] = seq + 1
        stamp = self.T["builtin_interfaces/msg/Time"](
            sec=t_ns // 1_000_000_000, nanosec=t_ns % 1_000_000_000
        )
        return self.T["std_msgs/msg/Header"](seq=seq, stamp=stamp, frame_id=frame_id)

    def _write(self, topic: str, t_ns: int, msg) -> None:
        self.writer.write(self.conns[topic], t_ns, self.ts.serialize_ros1(msg, msg.__msgtype__))

    def _vec3(self, x: float, y: float, z: float):
        return self.T["geometry_msgs/msg/Vector3"](x=float(x), y=float(y), z=float(z))

    def _transform(self, topic, t_ns, parent, child, xyz, quat):
        T = self.T
        return T["geometry_msgs/msg/TransformStamped"](
            header=self._header(topic, t_ns, parent),
            child_frame_id=child,
            transform=T["geometry_msgs/msg/Transform"](
                translation=self._vec3(*xyz),
                rotation=T["geometry_msgs/msg/Quaternion"](
                    x=quat[0], y=quat[1], z=quat[2], w=quat[3]
                ),
            ),
        )

    # --- topics ------------------------------------------------------------------------
    def write_odom(self, t_ns: int, xy_odom, yaw_rad: float, v_base, w_radps: float) -> None:
        """Pose of base_link in odom; twist (v_x, v_y) and ω in base_link."""
        T = self.T
        q = yaw_quaternion(yaw_rad)
        pose = T["geometry_msgs/msg/Pose"](
            position=T["geometry_msgs/msg/Point"](x=float(xy_odom[0]), y=float(xy_odom[1]), z=0.0),
            orientation=T["geometry_msgs/msg/Quaternion"](x=q[0], y=q[1], z=q[2], w=q[3]),
        )
        twist = T["geometry_msgs/msg/Twist"](
            linear=self._vec3(v_base[0], v_base[1], 0.0), angular=self._vec3(0.0, 0.0, w_radps)
        )
        msg = T["nav_msgs/msg/Odometry"](
            header=self._header(self.robot.odom_topic, t_ns, FRAME_ODOM),
            child_frame_id=FRAME_BASE,
            pose=T["geometry_msgs/msg/PoseWithCovariance"](pose=pose, covariance=ODOM_POSE_COV),
            twist=T["geometry_msgs/msg/TwistWithCovariance"](
                twist=twist, covariance=ODOM_TWIST_COV
            ),
        )
        self._write(self.robot.odom_topic, t_ns, msg)

    def write_tf(self, t_ns: int, xy_odom, yaw_rad: float) -> None:
        tf = self._transform(
            TOPIC_TF,
            t_ns,
            FRAME_ODOM,
            FRAME_BASE,
            (xy_odom[0], xy_odom[1], 0.0),
            yaw_quaternion(yaw_rad),
        )
        self._write(TOPIC_TF, t_ns, self.T["tf2_msgs/msg/TFMessage"](transforms=[tf]))

    def write_tf_static(self, t_ns: int) -> None:
        tf = self._transform(
            TOPIC_TF_STATIC,
            t_ns,
            FRAME_BASE,
            FRAME_LIDAR,
            self.robot.lidar_xyz_base_m,
            (0.0, 0.0, 0.0, 1.0),
        )
        self._write(TOPIC_TF_STATIC, t_ns, self.T["tf2_msgs/msg/TFMessage"](transforms=[tf]))

    def write_joy(self, t_ns: int, axes: list[float], buttons: list[int]) -> None:
        msg = self.T["sensor_msgs/msg/Joy"](
            header=self._header(self.robot.joy_topic, t_ns, ""),
            axes=np.asarray(axes, dtype=np.float32),
            buttons=np.asarray(buttons, dtype=np.int32),
        )
        self._write(self.robot.joy_topic, t_ns, msg)

    def write_cloud(self, t_ns: int, points: np.ndarray) -> None:
        T = self.T
        PF = T["sensor_msgs/msg/PointField"]
        fields = [
            PF(name=n, offset=o, datatype=d, count=1)
            for n, o, d in (
                ("x", 0, PF.FLOAT32),
                ("y", 4, PF.FLOAT32),
                ("z", 8, PF.FLOAT32),
                ("intensity", 12, PF.FLOAT32),
                ("ring", 16, PF.UINT16),
                ("time", 18, PF.FLOAT32),
            )
        ]
        step = points.dtype.itemsize
        msg = T["sensor_msgs/msg/PointCloud2"](
            header=self._header(TOPIC_LIDAR, t_ns, FRAME_LIDAR),
            height=1,
            width=len(points),
            fields=fields,
            is_bigendian=False,
            point_step=step,
            row_step=step * len(points),
            data=np.frombuffer(points.tobytes(), dtype=np.uint8),
            is_dense=True,
        )
        self._write(TOPIC_LIDAR, t_ns, msg)

    def write_image(self, t_ns: int, jpeg: bytes) -> None:
        msg = self.T["sensor_msgs/msg/CompressedImage"](
            header=self._header(self.robot.camera_topic, t_ns, FRAME_CAMERA),
            format="rgb8; jpeg compressed bgr8",
            data=np.frombuffer(jpeg, dtype=np.uint8),
        )
        self._write(self.robot.camera_topic, t_ns, msg)

    def write_people(
        self, t_ns: int, names: list[str], xy: np.ndarray, vel: np.ndarray, tags: list[list[str]]
    ) -> None:
        T = self.T
        Point = T["geometry_msgs/msg/Point"]
        people = [
            T["people_msgs/msg/Person"](
                name=n,
                position=Point(x=float(p[0]), y=float(p[1]), z=0.0),
                velocity=Point(x=float(v[0]), y=float(v[1]), z=0.0),
                reliability=1.0,
                tagnames=["situation", "state"],
                tags=tg,
            )
            for n, p, v, tg in zip(names, xy, vel, tags, strict=True)
        ]
        msg = T["people_msgs/msg/People"](
            header=self._header(TOPIC_PEOPLE, t_ns, FRAME_ODOM), people=people
        )
        self._write(TOPIC_PEOPLE, t_ns, msg)

    def write_marker(self, t_ns: int, text: str) -> None:
        self._write(TOPIC_SYNTHETIC, t_ns, self.T["std_msgs/msg/String"](data=text))
