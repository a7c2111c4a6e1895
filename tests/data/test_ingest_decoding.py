"""What ingest stores equals an independent decode of the same SYNTHETIC bag with rosbags'
own reader and deserialiser, whether the direct wire readers or the generic path run."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np
import pytest
from rosbags.highlevel import AnyReader
from sqlmodel import Session, select

from server.data import ingest as ingest_module
from server.data.bag_arrays import POINT_LIMIT_M, POINT_SCALE_M, BagArrays
from server.data.frames import yaw_from_quaternion
from server.data.ingest import ingest_paths
from server.data.pointcloud import decode_to_base_cm
from server.db.models import Bag
from server.sim.generate import generate


@pytest.fixture(scope="module")
def synthetic_bag(tmp_path_factory: pytest.TempPathFactory) -> Path:
    out = tmp_path_factory.mktemp("decode")
    [path] = generate(out, robot="jackal", bags=1, seconds=12, seed=3, lidar_h_res_deg=3.0)
    return path


def _stamp(msg: Any, t_bag: int) -> int:
    t = int(msg.header.stamp.sec) * 1_000_000_000 + int(msg.header.stamp.nanosec)
    return t if t > 0 else t_bag


def rosbags_decode(path: Path, extrinsics: dict[str, Any]) -> dict[str, Any]:
    """Every stream ingest keeps, decoded message by message with rosbags."""
    out: dict[str, Any] = {"odom": [], "scan_t": [], "scans": [], "joy": [], "people": []}
    out["camera"] = []
    with AnyReader([path]) as reader:
        for conn, t_bag, raw in reader.messages():
            topic = conn.topic
            if topic == "/camera/rgb/image_raw/compressed":
                out["camera"].append(t_bag)
                continue
            if topic not in {
                "/jackal_velocity_controller/odom",
                "/velodyne_points",
                "/bluetooth_teleop/joy",
                "/sidewalk/people_gt",
            }:
                continue
            msg = reader.deserialize(raw, conn.msgtype)
            if topic == "/jackal_velocity_controller/odom":
                p, q = msg.pose.pose.position, msg.pose.pose.orientation
                yaw = float(yaw_from_quaternion(q.x, q.y, q.z, q.w))
                tw = msg.twist.twist
                out["odom"].append((_stamp(msg, t_bag), p.x, p.y, yaw, tw.linear.x, tw.angular.z))
            elif topic == "/velodyne_points":
                T = np.asarray(extrinsics[msg.header.frame_id.lstrip("/")]["T_base_lidar"])
                out["scan_t"].append(_stamp(msg, t_bag))
                out["scans"].append(decode_to_base_cm(msg, T, POINT_SCALE_M, POINT_LIMIT_M))
            elif topic == "/bluetooth_teleop/joy":
                out["joy"].append((_stamp(msg, t_bag), msg.axes.copy(), msg.buttons.copy()))
            else:
                xyv = [[p.position.x, p.position.y, p.velocity.x, p.velocity.y] for p in msg.people]
                out["people"].append(
                    (
                        _stamp(msg, t_bag),
                        [p.name for p in msg.people],
                        np.array(xyv, np.float32).reshape(-1, 4),
                    )
                )
    return out


def ingested(engine: Any, home: Path, path: Path) -> BagArrays:
    [o] = ingest_paths([path], "decode", engine=engine, home=home)
    assert o.status == "ingested", o.message
    with Session(engine) as s:
        bag = s.exec(select(Bag)).one()
    return BagArrays(home / bag.arrays_dir)


def assert_matches_rosbags(arrays: BagArrays, path: Path) -> None:
    ref = rosbags_decode(path, arrays.meta["extrinsics"])
    assert len(ref["scans"]) > 100 and len(ref["people"]) > 100 and ref["camera"]
    odom = sorted(ref["odom"], key=lambda r: r[0])  # stable, as ingest sorts
    np.testing.assert_array_equal(arrays.odom_t_ns, [r[0] for r in odom])
    stored = np.asarray(arrays.odom)
    np.testing.assert_array_equal(stored[:, [0, 1, 3, 4]], [[r[1], r[2], r[4], r[5]] for r in odom])
    np.testing.assert_allclose(stored[:, 2], [r[3] for r in odom], rtol=0, atol=1e-12)
    np.testing.assert_array_equal(arrays.scan_t_ns, ref["scan_t"])
    np.testing.assert_array_equal(
        arrays.scan_offsets, np.cumsum([0] + [s.shape[0] for s in ref["scans"]])
    )
    np.testing.assert_array_equal(arrays.points_raw, np.concatenate(ref["scans"]))
    folder = arrays.folder
    np.testing.assert_array_equal(np.load(folder / "joy_t_ns.npy"), [r[0] for r in ref["joy"]])
    np.testing.assert_array_equal(np.load(folder / "joy_axes.npy"), [r[1] for r in ref["joy"]])
    np.testing.assert_array_equal(np.load(folder / "joy_buttons.npy"), [r[2] for r in ref["joy"]])
    np.testing.assert_array_equal(arrays.camera_t_ns(arrays.meta["cameras"][0]), ref["camera"])
    np.testing.assert_array_equal(
        np.load(folder / "people_t_ns.npy"), [r[0] for r in ref["people"]]
    )
    people = np.load(folder / "people.npy")
    names = arrays.meta["people_names"]
    assert [names[int(i)] for i in people[:, 0]] == [n for r in ref["people"] for n in r[1]]
    np.testing.assert_array_equal(people[:, 1:], np.concatenate([r[2] for r in ref["people"]]))


def test_direct_wire_readers_store_what_rosbags_decodes(
    engine: Any, home: Path, synthetic_bag: Path
) -> None:
    assert_matches_rosbags(ingested(engine, home, synthetic_bag), synthetic_bag)


def test_generic_deserialiser_path_stores_the_same(
    engine: Any, home: Path, synthetic_bag: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    # No md5 matches: every message goes through rosbags' deserialiser inside ingest.
    for name in ("ODOMETRY_MD5", "POINTCLOUD2_MD5", "JOY_MD5", "PEOPLE_MD5"):
        monkeypatch.setattr(ingest_module, name, "not-an-md5")
    assert_matches_rosbags(ingested(engine, home, synthetic_bag), synthetic_bag)
