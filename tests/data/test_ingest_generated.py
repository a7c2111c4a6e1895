"""Ingest of generated SYNTHETIC Jackal and Spot bags: every stream lands where it should."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from sqlmodel import Session, select

from server.data.bag_arrays import BagArrays
from server.data.camera_frames import nearest_frame
from server.data.ingest import ingest_paths
from server.data.queries import load_scenario
from server.db.models import Bag, Scenario
from server.sim.generate import generate


@pytest.fixture(scope="module")
def generated(tmp_path_factory: pytest.TempPathFactory) -> dict[str, Path]:
    out = tmp_path_factory.mktemp("gen")
    jackal = generate(
        out, robot="jackal", bags=1, seconds=40, seed=5, lidar_h_res_deg=4.0, first_id=1
    )
    spot = generate(out, robot="spot", bags=1, seconds=40, seed=6, lidar_h_res_deg=4.0, first_id=21)
    return {"jackal": jackal[0], "spot": spot[0]}


@pytest.mark.parametrize("robot", ["jackal", "spot"])
def test_generated_bag_ingests_completely(
    engine, home: Path, generated: dict[str, Path], robot: str
) -> None:
    bag_path = generated[robot]
    [o] = ingest_paths([bag_path], "gen", engine=engine, home=home)
    assert o.status == "ingested", o.message
    assert o.robot == robot  # recognised from its topics
    assert o.warnings == []  # TF present, LiDAR present
    with Session(engine) as s:
        bag = s.exec(select(Bag)).one()
        scen = s.exec(select(Scenario)).all()
    assert bag.synthetic and bag.has_lidar
    assert 38.0 < bag.duration_s < 40.5
    assert bag.n_scans == pytest.approx(400, abs=3)  # 10 Hz
    assert bag.tags, "tags.csv labels attached"
    arrays = BagArrays(home / bag.arrays_dir)
    assert arrays.meta["extrinsics"]["velodyne"]["source"] == "tf"
    # Ground returns sit near z = 0 in base_link once the mounting height is applied.
    pts = arrays.scan_points(10)
    assert np.percentile(pts[:, 2], 5) == pytest.approx(0.0, abs=0.15)
    # Joystick and camera index kept; ground-truth people (synthetic only) ingested.
    assert (arrays.folder / "joy_axes.npy").is_file()
    [camera] = arrays.meta["cameras"]
    frame = nearest_frame(arrays, bag_path, camera, int(arrays.camera_t_ns(camera)[3]) + 1000)
    assert frame.position == 3 and frame.data[:2] == b"\xff\xd8"  # JPEG
    names, people = arrays.people_at(int(arrays.odom_t_ns[len(arrays.odom_t_ns) // 2]))
    assert len(names) == people.shape[0]
    # Scenarios carry situation labels from situations.csv.
    assert scen and any(any(lab.islower() for lab in s.labels) for s in scen)
    sc = load_scenario(engine, scen[0].id)
    assert sc.synthetic and len(sc.scans_robot) >= 19
