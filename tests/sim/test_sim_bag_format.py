"""Generated bags look like SCAND bags: topics, types, ROS1 md5s, rates, frames, joystick."""

from __future__ import annotations

import json

import numpy as np
from rosbags.highlevel import AnyReader
from sim_helpers import odom_track, read_topic

from server.sim.teleop import decode

MD5 = {
    "nav_msgs/msg/Odometry": "cd5e73d190d741a2f92e81eda573aca7",
    "sensor_msgs/msg/PointCloud2": "1158d486dd51d683ce2f1be655c3c181",
    "tf2_msgs/msg/TFMessage": "94810edda583a504dfda3829e70d7eec",
    "sensor_msgs/msg/Joy": "5a9ea5f83505693b71e785041e67a8bb",
    "sensor_msgs/msg/CompressedImage": "8f7a12909da2c9d3332d540a0977563f",
    "std_msgs/msg/String": "992ce8a1687cec8c8bd883ec73ca41d1",
}


def _connections(bag):
    with AnyReader([bag]) as reader:
        return {c.topic: (c.msgtype, c.digest, c.msgcount) for c in reader.connections}, (
            reader.duration * 1e-9
        )


def test_jackal_topics_types_md5s_and_rates(campus_jackal):
    conns, duration_s = _connections(campus_jackal)
    expected = {
        "/jackal_velocity_controller/odom": ("nav_msgs/msg/Odometry", 50.0),
        "/bluetooth_teleop/joy": ("sensor_msgs/msg/Joy", 50.0),
        "/tf": ("tf2_msgs/msg/TFMessage", 50.0),
        "/velodyne_points": ("sensor_msgs/msg/PointCloud2", 10.0),
        "/sidewalk/people_gt": ("people_msgs/msg/People", 10.0),
        "/camera/rgb/image_raw/compressed": ("sensor_msgs/msg/CompressedImage", 5.0),
    }
    for topic, (msgtype, hz) in expected.items():
        got_type, digest, count = conns[topic]
        assert got_type == msgtype
        if msgtype in MD5:
            assert digest == MD5[msgtype], topic
        assert abs(count / duration_s - hz) < 0.1 * hz, (topic, count / duration_s)
    assert conns["/tf_static"][2] == 1
    assert conns["/sidewalk/synthetic"][2] == 1
    assert campus_jackal.name.startswith(("A_Jackal_Sim", "B_Jackal_Sim"))


def test_spot_topics(lab_spot):
    conns, _ = _connections(lab_spot)
    assert conns["/odom"][0] == "nav_msgs/msg/Odometry"
    assert conns["/joystick"][0] == "sensor_msgs/msg/Joy"
    assert "/image_raw/compressed" not in conns  # camera=False
    assert "_Spot_SimLab" in lab_spot.name


def test_frames_marker_and_stamps(campus_jackal):
    ((_, static),) = read_topic(campus_jackal, "/tf_static")
    tf = static.transforms[0]
    assert (tf.header.frame_id, tf.child_frame_id) == ("base_link", "velodyne")
    assert np.allclose(
        [tf.transform.translation.x, tf.transform.translation.y, tf.transform.translation.z],
        [0.22, 0.0, 0.38],
    )
    ((_, marker),) = read_topic(campus_jackal, "/sidewalk/synthetic")
    meta = json.loads(marker.data)
    assert meta["synthetic"] is True and meta["generator"] == "sidewalk"
    assert meta["family"] == "campus" and meta["seed"] == 2
    for t_ns, m in read_topic(campus_jackal, "/jackal_velocity_controller/odom")[:50]:
        assert t_ns == m.header.stamp.sec * 1_000_000_000 + m.header.stamp.nanosec
        assert (m.header.frame_id, m.child_frame_id) == ("odom", "base_link")
    (_, img), *_ = read_topic(campus_jackal, "/camera/rgb/image_raw/compressed")
    assert bytes(img.data[:2]) == b"\xff\xd8"  # JPEG


def test_joystick_encodes_commanded_velocity(campus_jackal, lab_spot):
    for bag, odom_topic, joy_topic, robot in (
        (campus_jackal, "/jackal_velocity_controller/odom", "/bluetooth_teleop/joy", "jackal"),
        (lab_spot, "/odom", "/joystick", "spot"),
    ):
        odom = odom_track(bag, odom_topic)
        joys = read_topic(bag, joy_topic)
        assert len(joys[0][1].buttons) == 12
        cmd = np.array([decode(robot, m.axes) for _, m in joys])
        assert np.max(np.abs(cmd[:, 0] - odom[:, 4])) < 0.05
        assert np.max(np.abs(cmd[:, 2] - odom[:, 6])) < 0.05
        assert odom[:, 4].max() <= (2.0 if robot == "jackal" else 1.6) + 0.05
        assert odom[:, 4].max() > 0.8  # it actually drives


def test_odometry_is_consistent_with_its_twist(campus_jackal):
    o = odom_track(campus_jackal, "/jackal_velocity_controller/odom")
    dt = np.diff(o[:, 0])
    step = np.hypot(np.diff(o[:, 1]), np.diff(o[:, 2]))
    assert np.allclose(dt, 0.02, atol=1e-6)
    assert np.max(np.abs(step / dt - o[:-1, 4])) < 0.05
