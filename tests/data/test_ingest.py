"""Ingestion of hand-made and real bags, including every kind of bad input."""

from __future__ import annotations

import shutil
from pathlib import Path

import numpy as np
import pytest
from sqlmodel import Session, select

from server.data.bag_arrays import BagArrays
from server.data.ingest import IngestOptions, ingest_paths
from server.data.queries import load_scenario
from server.data.scenarios import ScenarioParams
from server.data.topic_map import Extrinsics
from server.db.models import Bag, BagLabel, Scenario, ScenarioLabel
from tests.utils.bags import (
    BASE_NS,
    Msg,
    pointcloud,
    straight_drive,
    tf_message,
    wall_cloud,
    write_bag,
)


def lidar_bag(path: Path, *, with_tf: bool = True, n_odom: int = 900) -> Path:
    """A Jackal bag: 18 s along +x at 1 m/s, a wall cloud at 10 Hz, optional /tf_static."""
    msgs = straight_drive(n_odom)
    for k in range(int(n_odom / 5)):
        t = BASE_NS + k * 100_000_000
        msgs.append(Msg("/velodyne_points", t, pointcloud(t, wall_cloud(32))))
    if with_tf:
        msgs.append(
            Msg(
                "/tf_static", BASE_NS, tf_message(BASE_NS, "base_link", "velodyne", (0.5, 0.0, 0.4))
            )
        )
    return write_bag(path, msgs)


def rows(engine, model):  # noqa: ANN001, ANN201
    with Session(engine) as s:
        return s.exec(select(model)).all()


def test_lidar_bag_points_in_base_link(engine, home: Path, tmp_path: Path) -> None:
    bag = lidar_bag(tmp_path / "A_Jackal_Test_Test_Mon_Dec_14_1.bag")
    [o] = ingest_paths([bag], "t", engine=engine, home=home)
    assert o.status == "ingested", o.message
    assert o.robot == "jackal"
    b = rows(engine, Bag)[0]
    assert b.has_lidar and b.n_scans == 180 and b.n_odom == 900
    arrays = BagArrays(home / b.arrays_dir)
    pts = arrays.scan_points(0)
    np.testing.assert_allclose(
        pts[:, 0], 3.5, atol=0.006
    )  # stored in centimetres  # wall at 3 m + 0.5 m lidar offset
    np.testing.assert_allclose(
        pts[:, 2], wall_cloud(32)["z"] + 0.4, atol=0.006
    )  # stored in centimetres
    assert arrays.meta["extrinsics"]["velodyne"]["source"] == "tf"


def test_scenario_window_in_robot_frame(engine, home: Path, tmp_path: Path) -> None:
    bag = lidar_bag(tmp_path / "A_Jackal_Test_Test_Mon_Dec_14_1.bag")
    ingest_paths([bag], "t", engine=engine, home=home)
    first = rows(engine, Scenario)[0]
    sc = load_scenario(engine, first.id)
    assert np.isclose(sc.t_s, 2.0)
    # 2 s at 10 Hz: scans in (t - 2 s, t]
    assert len(sc.scans_robot) == 20
    assert (sc.scan_dt_s <= 0).all() and (sc.scan_dt_s > -2.0).all()
    # The wall is 3.5 m ahead of base_link at scan time; the robot drove on since.
    for dt, pts in zip(sc.scan_dt_s, sc.scans_robot, strict=True):
        np.testing.assert_allclose(pts[:, 0], 3.5 + dt * 1.0, atol=1e-3)
    np.testing.assert_allclose(sc.goal_robot, [10.0, 0.0], atol=0.03)
    assert sc.demo_robot[0].tolist() == [0.0, 0.0]
    assert sc.odom_history_robot[-1, 0] == 0.0 and sc.odom_history_robot[0, 0] >= -2.0


def test_default_extrinsics_when_no_tf(engine, home: Path, tmp_path: Path) -> None:
    bag = lidar_bag(tmp_path / "A_Jackal_Test_Test_Mon_Dec_14_1.bag", with_tf=False)
    [o] = ingest_paths([bag], "t", engine=engine, home=home)
    assert o.status == "ingested"
    assert any("robot default extrinsics" in w for w in o.warnings)
    pts = BagArrays(home / rows(engine, Bag)[0].arrays_dir).scan_points(0)
    np.testing.assert_allclose(
        pts[:, 0], 3.22, atol=0.006
    )  # stored in centimetres  # robots.yaml: Jackal x = 0.22 m


def test_extrinsics_override(engine, home: Path, tmp_path: Path) -> None:
    bag = lidar_bag(tmp_path / "A_Jackal_Test_Test_Mon_Dec_14_1.bag", with_tf=False)
    opts = IngestOptions(lidar_extrinsics=Extrinsics((1.0, 0.0, 0.0), (0.0, 0.0, 90.0)))
    [o] = ingest_paths([bag], "t", engine=engine, home=home, opts=opts)
    pts = BagArrays(home / rows(engine, Bag)[0].arrays_dir).scan_points(0)
    # yaw 90 deg: sensor x -> base y
    np.testing.assert_allclose(pts[:, 1], 3.0, atol=0.006)  # stored in centimetres
    np.testing.assert_allclose(
        pts[:, 0], 1.0 - wall_cloud(32)["y"], atol=0.006
    )  # stored in centimetres
    assert o.status == "ingested"


def test_real_jackal_bag(engine, home: Path, real_bag: Path) -> None:
    [o] = ingest_paths([real_bag], "real", engine=engine, home=home)
    assert o.status == "ingested", o.message
    assert o.robot == "jackal"
    assert any("no LiDAR" in w for w in o.warnings)
    b = rows(engine, Bag)[0]
    assert b.has_lidar is False
    assert b.n_odom == 3060
    assert b.sha256 == "dfe8598a24e997c7a9646002552589e007ed7b92cf8e3fa70cac4d108e299ae7"
    assert 60.0 < b.duration_s < 61.5
    scen = rows(engine, Scenario)
    assert len(scen) > 0
    arrays = BagArrays(home / b.arrays_dir)
    for s in scen:
        d = np.linalg.norm(arrays.poses[s.goal_index, :2] - arrays.poses[s.odom_index, :2])
        assert d >= 10.0


def test_unchanged_bag_is_not_ingested_twice(engine, home: Path, real_bag: Path) -> None:
    ingest_paths([real_bag], "real", engine=engine, home=home)
    [o] = ingest_paths([real_bag], "real", engine=engine, home=home)
    assert o.status == "skipped"
    assert len(rows(engine, Bag)) == 1
    # Other scenario parameters are a different ingest.
    opts = IngestOptions(scenario=ScenarioParams(stride_s=1.0))
    [o2] = ingest_paths([real_bag], "real", engine=engine, home=home, opts=opts)
    assert o2.status == "ingested"
    assert len(rows(engine, Bag)) == 2


def test_bad_inputs_beside_a_good_bag(engine, home: Path, tmp_path: Path) -> None:
    good = lidar_bag(tmp_path / "A_Jackal_Good_Good_Mon_Dec_14_1.bag")
    truncated = tmp_path / "A_Jackal_Cut_Cut_Mon_Dec_14_2.bag"
    data = good.read_bytes()
    truncated.write_bytes(data[: len(data) // 2])
    empty = tmp_path / "A_Jackal_Empty_Empty_Mon_Dec_14_3.bag"
    empty.write_bytes(b"")
    notbag = tmp_path / "notes.bag"
    notbag.write_text("these are my notes, not a bag\n")
    no_odom = write_bag(
        tmp_path / "A_Jackal_NoOdom_X_Mon_Dec_14_4.bag",
        [Msg("/velodyne_points", BASE_NS, pointcloud(BASE_NS, wall_cloud(8)))],
    )
    unknown = write_bag(tmp_path / "mystery.bag", straight_drive(100, topic="/robot/odom"))
    outcomes = ingest_paths([tmp_path], "mixed", engine=engine, home=home)
    by_name = {o.path.name: o for o in outcomes}
    assert by_name[good.name].status == "ingested"
    assert "truncated or corrupt" in by_name[truncated.name].message
    assert "empty" in by_name[empty.name].message
    assert "not a ROS1 bag" in by_name[notbag.name].message
    assert "no odometry" in by_name[no_odom.name].message
    assert (
        "unknown robot" in by_name[unknown.name].message
        and "--robot" in by_name[unknown.name].message
    )
    for name, o in by_name.items():
        if o.status == "failed":
            assert str(tmp_path / name) in o.message  # names the file
    # Nothing of the failed bags is left behind: one bag row, one arrays folder, no temp folders.
    assert [b.file_name for b in rows(engine, Bag)] == [good.name]
    assert [p.name for p in (home / "arrays").iterdir()] == [
        Path(rows(engine, Bag)[0].arrays_dir).name
    ]


def test_unknown_robot_forced(engine, home: Path, tmp_path: Path) -> None:
    msgs = straight_drive(800, topic="/odom")
    bag = write_bag(tmp_path / "walk.bag", msgs)
    [o] = ingest_paths([bag], "t", engine=engine, home=home)
    assert o.status == "failed"
    [o] = ingest_paths([bag], "t", engine=engine, home=home, opts=IngestOptions(robot="spot"))
    assert o.status == "ingested" and o.robot == "spot"


def test_robot_from_file_name(engine, home: Path, tmp_path: Path) -> None:
    bag = write_bag(
        tmp_path / "B_Spot_GDC_AHG_Mon_Nov_15_116.bag", straight_drive(800, topic="/odom")
    )
    [o] = ingest_paths([bag], "t", engine=engine, home=home)
    assert o.status == "ingested" and o.robot == "spot"


def test_sidecar_tags_and_situations(engine, home: Path, tmp_path: Path) -> None:
    bag = lidar_bag(tmp_path / "A_Jackal_Test_Test_Mon_Dec_14_1.bag")
    (tmp_path / "tags.csv").write_text(f'bag,tags\n{bag.name},"Sidewalk, With Traffic"\n')
    (tmp_path / "situations.csv").write_text(
        "bag,situation,t_start_s,t_end_s\n"
        f"{bag.name},narrow_doorway,2.0,3.0\n{bag.stem},frontal_approach,20.0,30.0\n"
    )
    ingest_paths([bag], "t", engine=engine, home=home)
    b = rows(engine, Bag)[0]
    assert b.tags == ["Sidewalk", "With Traffic"]
    assert {(lab.label, lab.t_start_s) for lab in rows(engine, BagLabel)} == {
        ("narrow_doorway", 2.0),
        ("frontal_approach", 20.0),
    }
    scen = rows(engine, Scenario)
    # Scenario at t = 2 s (demo 2 s..12 s) overlaps the doorway; later ones do not.
    assert "narrow_doorway" in scen[0].labels and "Sidewalk" in scen[0].labels
    assert all("narrow_doorway" not in s.labels for s in scen if s.t_s > 3.0)
    assert all("frontal_approach" not in s.labels for s in scen)  # bag ends at 18 s
    sources = {(lab.label, lab.source) for lab in rows(engine, ScenarioLabel)}
    assert ("Sidewalk", "tag") in sources and ("narrow_doorway", "situation") in sources


def test_bad_sidecar_names_file_and_line(engine, home: Path, tmp_path: Path) -> None:
    bag = lidar_bag(tmp_path / "A_Jackal_Test_Test_Mon_Dec_14_1.bag")
    (tmp_path / "situations.csv").write_text(
        f"bag,situation,t_start_s,t_end_s\n{bag.name},x,abc,3\n"
    )
    [o] = ingest_paths([bag], "t", engine=engine, home=home)
    assert o.status == "failed"
    assert "situations.csv:2" in o.message and "t_start_s" in o.message


def test_missing_arrays_are_reingested(engine, home: Path, real_bag: Path) -> None:
    ingest_paths([real_bag], "real", engine=engine, home=home)
    shutil.rmtree(home / rows(engine, Bag)[0].arrays_dir)
    [o] = ingest_paths([real_bag], "real", engine=engine, home=home)
    assert o.status == "ingested", o.message
    assert len(rows(engine, Bag)) == 1
    assert (home / rows(engine, Bag)[0].arrays_dir / "meta.json").is_file()


@pytest.mark.parametrize("robot", ["jackal", "spot"])
def test_lidar_missing_frame_id_defaults(engine, home: Path, tmp_path: Path, robot: str) -> None:
    topic = "/jackal_velocity_controller/odom" if robot == "jackal" else "/odom"
    msgs = straight_drive(600, topic=topic)
    msgs.append(
        Msg("/velodyne_points", BASE_NS + 10, pointcloud(BASE_NS + 10, wall_cloud(4), frame=""))
    )
    bag = write_bag(tmp_path / "x.bag", msgs)
    [o] = ingest_paths([bag], "t", engine=engine, home=home, opts=IngestOptions(robot=robot))
    assert o.status == "ingested"
    assert rows(engine, Bag)[0].n_scans == 1


@pytest.mark.parametrize("bad", [0, 4])  # the first cloud is decoded by the reading thread
def test_undecodable_cloud_is_skipped_with_a_warning(
    engine, home: Path, tmp_path: Path, bad: int
) -> None:
    msgs = straight_drive(600)
    for k in range(10):
        t = BASE_NS + k * 100_000_000
        pts = wall_cloud(16)
        if k == bad:  # no z field
            pts = np.zeros(16, dtype=[("x", "<f4"), ("y", "<f4"), ("intensity", "<f4")])
        msgs.append(Msg("/velodyne_points", t, pointcloud(t, pts)))
    bag = write_bag(tmp_path / "A_Jackal_T_T_Mon_Dec_14_1.bag", msgs)
    [o] = ingest_paths([bag], "t", engine=engine, home=home)
    assert o.status == "ingested"
    assert any("skipped 1 undecodable cloud" in w and "no 'z' field" in w for w in o.warnings)
    b = rows(engine, Bag)[0]
    assert b.n_scans == 9
    arrays = BagArrays(home / b.arrays_dir)
    assert arrays.scan_offsets.tolist() == [16 * k for k in range(10)]
    assert BASE_NS + bad * 100_000_000 not in arrays.scan_t_ns.tolist()
