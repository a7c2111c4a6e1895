"""Write small hand-made ROS1 bags with the rosbags writer (genuine ROS1 message types)."""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from rosbags.rosbag1 import Writer
from rosbags.typesys import Stores, get_types_from_msg, get_typestore

TS = get_typestore(Stores.ROS1_NOETIC)
TS.register(
    get_types_from_msg("geometry_msgs/TransformStamped[] transforms\n", "tf2_msgs/msg/TFMessage")
)
T = TS.types
BASE_NS = 1_700_000_000_000_000_000

POINTFIELD = {"i1": 1, "u1": 2, "i2": 3, "u2": 4, "i4": 5, "u4": 6, "f4": 7, "f8": 8}


def header(t_ns: int, frame: str, seq: int = 0):  # noqa: ANN201
    return T["std_msgs/msg/Header"](
        seq=seq,
        stamp=T["builtin_interfaces/msg/Time"](
            sec=t_ns // 1_000_000_000, nanosec=t_ns % 1_000_000_000
        ),
        frame_id=frame,
    )


def odometry(t_ns: int, x: float, y: float, yaw: float, v: float = 0.0, w: float = 0.0):  # noqa: ANN201
    g = T
    pose = g["geometry_msgs/msg/Pose"](
        position=g["geometry_msgs/msg/Point"](x=x, y=y, z=0.0),
        orientation=g["geometry_msgs/msg/Quaternion"](
            x=0.0, y=0.0, z=np.sin(yaw / 2), w=np.cos(yaw / 2)
        ),
    )
    twist = g["geometry_msgs/msg/Twist"](
        linear=g["geometry_msgs/msg/Vector3"](x=v, y=0.0, z=0.0),
        angular=g["geometry_msgs/msg/Vector3"](x=0.0, y=0.0, z=w),
    )
    return g["nav_msgs/msg/Odometry"](
        header=header(t_ns, "odom"),
        child_frame_id="base_link",
        pose=g["geometry_msgs/msg/PoseWithCovariance"](pose=pose, covariance=np.zeros(36)),
        twist=g["geometry_msgs/msg/TwistWithCovariance"](twist=twist, covariance=np.zeros(36)),
    )


def pointcloud(
    t_ns: int, points: np.ndarray, frame: str = "velodyne", row_pad: int = 0, height: int = 1
):  # noqa: ANN201
    """A PointCloud2 from a numpy structured array (its dtype is the layout, padding included)."""
    dt = points.dtype
    fields = []
    for name in dt.names:
        sub, offset = dt.fields[name][:2]
        base = sub.base if sub.shape else sub
        fields.append(
            T["sensor_msgs/msg/PointField"](
                name=name,
                offset=offset,
                datatype=POINTFIELD[base.str[1:]],
                count=int(np.prod(sub.shape) or 1),
            )
        )
    big = dt.fields[dt.names[0]][0].byteorder == ">"
    width = points.shape[0] // height
    row = points.reshape(height, width).view(np.uint8).reshape(height, -1)
    if row_pad:
        row = np.concatenate([row, np.zeros((height, row_pad), np.uint8)], axis=1)
    return T["sensor_msgs/msg/PointCloud2"](
        header=header(t_ns, frame),
        height=height,
        width=width,
        fields=fields,
        is_bigendian=big,
        point_step=dt.itemsize,
        row_step=row.shape[1],
        data=row.reshape(-1).copy(),
        is_dense=False,
    )


def tf_message(t_ns: int, parent: str, child: str, xyz: Sequence[float]):  # noqa: ANN201
    g = T
    tr = g["geometry_msgs/msg/TransformStamped"](
        header=header(t_ns, parent),
        child_frame_id=child,
        transform=g["geometry_msgs/msg/Transform"](
            translation=g["geometry_msgs/msg/Vector3"](x=xyz[0], y=xyz[1], z=xyz[2]),
            rotation=g["geometry_msgs/msg/Quaternion"](x=0.0, y=0.0, z=0.0, w=1.0),
        ),
    )
    return g["tf2_msgs/msg/TFMessage"](transforms=[tr])


@dataclass
class Msg:
    topic: str
    t_ns: int
    msg: object


def write_bag(path: Path, messages: list[Msg]) -> Path:
    """Write messages (any order) into a new bag at ``path``."""
    with Writer(path) as w:
        conns = {}
        for m in sorted(messages, key=lambda m: m.t_ns):
            typ = m.msg.__msgtype__
            if m.topic not in conns:
                conns[m.topic] = w.add_connection(m.topic, typ, typestore=TS)
            w.write(conns[m.topic], m.t_ns, TS.serialize_ros1(m.msg, typ))
    return path


def straight_drive(
    n: int = 600,
    hz: float = 50.0,
    speed: float = 1.0,
    topic: str = "/jackal_velocity_controller/odom",
) -> list[Msg]:
    """Odometry of a robot driving along +x at ``speed`` m/s."""
    out = []
    for i in range(n):
        t = BASE_NS + int(i * 1e9 / hz)
        out.append(Msg(topic, t, odometry(t, speed * i / hz, 0.0, 0.0, v=speed)))
    return out


XYZIRT = np.dtype(
    {
        "names": ["x", "y", "z", "intensity", "ring", "time"],
        "formats": ["<f4", "<f4", "<f4", "<f4", "<u2", "<f4"],
        "offsets": [0, 4, 8, 12, 16, 18],
        "itemsize": 22,
    }
)


def wall_cloud(n: int = 64, x: float = 3.0, dtype: np.dtype = XYZIRT) -> np.ndarray:
    """Points on a wall at ``x`` metres in front of the sensor."""
    pts = np.zeros(n, dtype=dtype)
    pts["x"] = x
    pts["y"] = np.linspace(-2, 2, n)
    pts["z"] = np.linspace(-0.3, 1.0, n)
    if "intensity" in dtype.names:
        pts["intensity"] = np.arange(n)
    return pts
