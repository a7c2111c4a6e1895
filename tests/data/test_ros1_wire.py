"""The direct PointCloud2, Joy and People readers give what rosbags' deserialiser gives."""

from __future__ import annotations

import numpy as np
import pytest

from server.data.pointcloud import cloud_points, decode_to_base_cm
from server.data.ros1_wire import (
    JOY_MD5,
    PEOPLE_MD5,
    POINTCLOUD2_MD5,
    WireError,
    parse_joy,
    parse_people,
    parse_pointcloud2,
)
from server.sim.bag_writer import make_typestore
from tests.utils.bags import TS, header, pointcloud, wall_cloud

PEOPLE_TS = make_typestore()


@pytest.mark.parametrize(("frame", "row_pad", "height"), [("velodyne", 0, 1), ("", 6, 4)])
def test_pointcloud2_matches_rosbags(frame: str, row_pad: int, height: int) -> None:
    pts = wall_cloud(48)
    msg = pointcloud(1_700_000_001_250_000_000, pts, frame=frame, row_pad=row_pad, height=height)
    raw = TS.serialize_ros1(msg, "sensor_msgs/msg/PointCloud2")
    back = TS.deserialize_ros1(raw, "sensor_msgs/msg/PointCloud2")
    got = parse_pointcloud2(raw)
    assert got.stamp_ns == back.header.stamp.sec * 1_000_000_000 + back.header.stamp.nanosec
    assert got.frame_id == back.header.frame_id == frame
    assert (got.height, got.width, got.point_step, got.row_step, got.is_bigendian) == (
        back.height,
        back.width,
        back.point_step,
        back.row_step,
        back.is_bigendian,
    )
    assert [(f.name, f.offset, f.datatype, f.count) for f in got.fields] == [
        (f.name, f.offset, f.datatype, f.count) for f in back.fields
    ]
    np.testing.assert_array_equal(got.data, back.data)
    np.testing.assert_array_equal(cloud_points(got), cloud_points(back))
    T = np.eye(4)
    T[:3, 3] = [0.5, 0.0, 0.4]
    np.testing.assert_array_equal(
        decode_to_base_cm(got, T, 0.01, 327.0), decode_to_base_cm(back, T, 0.01, 327.0)
    )


def test_pointcloud2_payload_is_a_view_not_a_copy() -> None:
    raw = bytearray(TS.serialize_ros1(pointcloud(0, wall_cloud(8)), "sensor_msgs/msg/PointCloud2"))
    got = parse_pointcloud2(memoryview(raw))
    before = int(got.data[0])
    raw[len(raw) - 1 - got.data.size] ^= 0xFF  # the first payload byte (is_dense follows it)
    assert int(got.data[0]) == before ^ 0xFF


def test_truncated_pointcloud2_is_an_error() -> None:
    raw = TS.serialize_ros1(pointcloud(0, wall_cloud(8)), "sensor_msgs/msg/PointCloud2")
    with pytest.raises(WireError, match="runs past the message"):
        parse_pointcloud2(raw[:-20])
    with pytest.raises(WireError, match="truncated"):
        parse_pointcloud2(raw[:30])


def test_joy_matches_rosbags_and_outlives_the_buffer() -> None:
    msg = TS.types["sensor_msgs/msg/Joy"](
        header=header(1_700_000_002_000_000_007, "joy"),
        axes=np.array([0.25, -1.0, 0.0, 0.5], dtype=np.float32),
        buttons=np.array([1, 0, 0, 1, 7], dtype=np.int32),
    )
    raw = bytearray(TS.serialize_ros1(msg, "sensor_msgs/msg/Joy"))
    back = TS.deserialize_ros1(bytes(raw), "sensor_msgs/msg/Joy")
    stamp, axes, buttons = parse_joy(memoryview(raw))
    raw[:] = bytes(len(raw))  # the buffer is reused: the parsed arrays must not change
    assert stamp == 1_700_000_002_000_000_007
    assert axes.dtype == np.float32 and buttons.dtype == np.int32
    np.testing.assert_array_equal(axes, back.axes)
    np.testing.assert_array_equal(buttons, back.buttons)


def test_people_match_rosbags() -> None:
    g = PEOPLE_TS.types
    people = [
        g["people_msgs/msg/Person"](
            name=name,
            position=g["geometry_msgs/msg/Point"](x=x, y=-x / 3, z=0.0),
            velocity=g["geometry_msgs/msg/Point"](x=0.1 * x, y=0.7, z=0.0),
            reliability=0.9,
            tagnames=tags[0],
            tags=tags[1],
        )
        for name, x, tags in [
            ("p1", 1.0 / 3.0, (["situation", "state"], ["large_crowd", "walking"])),
            ("pedestrian_long_name", 138.1683745656765, ([], [])),
            ("", -2.5, (["a"], ["b"])),
        ]
    ]
    msg = g["people_msgs/msg/People"](
        header=header(1_700_000_003_000_000_000, "odom"), people=people
    )
    raw = PEOPLE_TS.serialize_ros1(msg, "people_msgs/msg/People")
    back = PEOPLE_TS.deserialize_ros1(raw, "people_msgs/msg/People")
    stamp, names, xyv = parse_people(raw)
    assert stamp == 1_700_000_003_000_000_000
    assert names == [p.name for p in back.people]
    expected = np.array(
        [[p.position.x, p.position.y, p.velocity.x, p.velocity.y] for p in back.people],
        dtype=np.float32,
    )
    np.testing.assert_array_equal(xyv, expected)
    empty = g["people_msgs/msg/People"](header=header(5, "odom"), people=[])
    stamp, names, xyv = parse_people(PEOPLE_TS.serialize_ros1(empty, "people_msgs/msg/People"))
    assert (stamp, names, xyv.shape) == (5, [], (0, 4))
    with pytest.raises(WireError, match="truncated"):
        parse_people(raw[:-9])


def test_md5s_are_the_ros1_ones() -> None:
    assert TS.generate_msgdef("sensor_msgs/msg/PointCloud2")[1] == POINTCLOUD2_MD5
    assert TS.generate_msgdef("sensor_msgs/msg/Joy")[1] == JOY_MD5
    assert PEOPLE_TS.generate_msgdef("people_msgs/msg/People")[1] == PEOPLE_MD5
