"""PointCloud2 decoding from the message's own layout description."""

from __future__ import annotations

import numpy as np
import pytest

from server.data.pointcloud import PointCloudError, decode_xyzi
from tests.utils.bags import TS, XYZIRT, pointcloud, wall_cloud


def roundtrip(msg):  # noqa: ANN001, ANN201
    """Serialise and deserialise as a reader would see the message."""
    raw = TS.serialize_ros1(msg, "sensor_msgs/msg/PointCloud2")
    return TS.deserialize_ros1(raw, "sensor_msgs/msg/PointCloud2")


def expected(pts: np.ndarray) -> np.ndarray:
    inten = pts["intensity"] if "intensity" in pts.dtype.names else np.zeros(len(pts))
    return np.column_stack([pts["x"], pts["y"], pts["z"], inten]).astype(np.float32)


def test_velodyne_layout() -> None:
    pts = wall_cloud(50)
    got = decode_xyzi(roundtrip(pointcloud(0, pts)))
    np.testing.assert_array_equal(got, expected(pts))


def test_reordered_fields_padding_and_extras() -> None:
    dt = np.dtype(
        {
            "names": ["ring", "intensity", "time", "z", "y", "x", "label"],
            "formats": ["<u2", "<f4", "<f8", "<f4", "<f4", "<f4", "<u1"],
            "offsets": [0, 4, 8, 20, 24, 32, 40],
            "itemsize": 48,
        }
    )
    pts = wall_cloud(40, dtype=dt)
    pts["ring"] = 7
    got = decode_xyzi(roundtrip(pointcloud(0, pts)))
    np.testing.assert_array_equal(got, expected(pts))


def test_big_endian() -> None:
    dt = np.dtype(
        {
            "names": ["x", "y", "z", "intensity"],
            "formats": [">f4", ">f4", ">f4", ">f4"],
            "offsets": [0, 4, 8, 16],
            "itemsize": 32,
        }
    )
    pts = wall_cloud(33, dtype=dt)
    msg = roundtrip(pointcloud(0, pts))
    assert msg.is_bigendian
    np.testing.assert_allclose(decode_xyzi(msg), expected(pts))


def test_float64_xyz_without_intensity() -> None:
    dt = np.dtype([("x", "<f8"), ("y", "<f8"), ("z", "<f8")])
    pts = np.zeros(5, dtype=dt)
    pts["x"] = [1, 2, 3, 4, 5]
    got = decode_xyzi(roundtrip(pointcloud(0, pts)))
    np.testing.assert_array_equal(got[:, 0], [1, 2, 3, 4, 5])
    np.testing.assert_array_equal(got[:, 3], 0.0)


def test_row_step_padding_in_organised_cloud() -> None:
    pts = wall_cloud(24)
    msg = roundtrip(pointcloud(0, pts, row_pad=10, height=4))
    assert msg.row_step == 6 * 22 + 10
    np.testing.assert_array_equal(decode_xyzi(msg), expected(pts))


def test_nans_dropped() -> None:
    pts = wall_cloud(10)
    pts["x"][[2, 5]] = np.nan
    pts["z"][7] = np.inf
    got = decode_xyzi(roundtrip(pointcloud(0, pts)))
    assert got.shape == (7, 4)
    assert np.isfinite(got).all()


def test_missing_axis_is_an_error() -> None:
    dt = np.dtype([("x", "<f4"), ("y", "<f4"), ("intensity", "<f4")])
    with pytest.raises(PointCloudError, match="no 'z' field"):
        decode_xyzi(roundtrip(pointcloud(0, np.zeros(3, dtype=dt))))


def test_truncated_payload_is_an_error() -> None:
    msg = pointcloud(0, wall_cloud(10))
    msg.data = msg.data[:-5]
    with pytest.raises(PointCloudError, match="bytes"):
        decode_xyzi(msg)


def test_field_outside_point_step_is_an_error() -> None:
    msg = pointcloud(0, wall_cloud(4, dtype=XYZIRT))
    msg.fields[0].offset = 20
    with pytest.raises(PointCloudError, match="does not fit"):
        decode_xyzi(msg)


def test_decode_to_base_cm_rounds_and_drops_far_and_nan_points() -> None:
    from server.data.pointcloud import decode_to_base_cm

    pts = wall_cloud(4)
    pts["x"] = [1.004, 400.0, 0.0, np.nan]
    pts["y"] = [2.006, 0.0, 0.0, 0.0]
    pts["z"] = [-0.5, 0.0, 0.0, 0.0]
    pts["intensity"] = [17, 1, 300, 5]
    T = np.eye(4)
    T[:3, :3] = [[0, -1, 0], [1, 0, 0], [0, 0, 1]]  # yaw +90 deg
    T[:3, 3] = [0.1, 0.0, 0.4]
    q = decode_to_base_cm(roundtrip(pointcloud(0, pts)), T, 0.01, 327.0)
    assert q.dtype == np.int16
    np.testing.assert_array_equal(q, [[-191, 100, -10, 17], [10, 0, 40, 300]])


@pytest.mark.parametrize(
    "layout", ["velodyne", "reordered", "big_endian", "float64", "no_intensity"]
)
def test_compiled_and_numpy_paths_agree(layout: str) -> None:
    from server.data.pointcloud import _to_base_cm_numpy, cloud_points, decode_to_base_cm

    dts = {
        "velodyne": XYZIRT,
        "reordered": np.dtype(
            {
                "names": ["intensity", "z", "y", "x"],
                "formats": ["<u1", "<f4", "<f4", "<f4"],
                "offsets": [0, 1, 5, 9],
                "itemsize": 15,
            }
        ),
        "big_endian": np.dtype([("x", ">f4"), ("y", ">f4"), ("z", ">f4"), ("intensity", ">f4")]),
        "float64": np.dtype([("x", "<f8"), ("y", "<f8"), ("z", "<f8"), ("intensity", "<f8")]),
        "no_intensity": np.dtype([("x", "<f4"), ("y", "<f4"), ("z", "<f4")]),
    }
    rng = np.random.default_rng(3)
    pts = np.zeros(500, dtype=dts[layout])
    for a in ("x", "y", "z"):
        pts[a] = rng.normal(scale=20, size=500)
    pts["x"][7] = np.nan
    pts["y"][9] = 500.0
    if "intensity" in pts.dtype.names:
        pts["intensity"] = rng.integers(0, 255, size=500)
    T = np.eye(4)
    T[:3, :3] = [[0.8, -0.6, 0], [0.6, 0.8, 0], [0, 0, 1]]
    T[:3, 3] = [0.22, 0.0, 0.38]
    msg = roundtrip(pointcloud(0, pts))
    got = decode_to_base_cm(msg, T, 0.01, 327.0)
    R = (T[:3, :3] / 0.01).astype(np.float32)
    t = (T[:3, 3] / 0.01).astype(np.float32)
    cp = cloud_points(msg)
    ref = _to_base_cm_numpy(cp, cp.dtype.names, R, t, np.float32(32700.0))
    np.testing.assert_array_equal(got, ref)
    assert got.shape[0] == 498
    # And both are right to the centimetre.
    keep = np.isfinite(pts["x"]) & (np.abs(pts["y"]) < 300)
    xyz = np.column_stack([pts[a][keep] for a in ("x", "y", "z")]).astype(np.float64)
    np.testing.assert_allclose(got[:, :3] * 0.01, xyz @ T[:3, :3].T + T[:3, 3], atol=0.0051 + 1e-4)


def test_compiled_path_drops_every_non_finite_and_overflowing_point() -> None:
    """The compiled pass has no finiteness test of its own (NaN or infinite inputs fail its
    range test): it must still agree with the numpy path, which has one, point for point."""
    from server.data.pointcloud import _to_base_cm_numpy, cloud_points, decode_to_base_cm

    rng = np.random.default_rng(11)
    pts = np.zeros(4000, dtype=XYZIRT)
    for a in ("x", "y", "z"):
        pts[a] = rng.normal(scale=60, size=pts.shape[0])
    pts["intensity"] = rng.normal(scale=2e4, size=pts.shape[0])  # clipped both ways
    pts["intensity"][:4] = [np.inf, -np.inf, 32767.9, -0.9]
    pts["x"][:600:3] = 0.005 * np.arange(200)  # half-centimetre ties for rint
    for k, axis in enumerate(("x", "y", "z")):
        pts[axis][1000 + k :: 97] = np.nan
        pts[axis][1030 + k :: 89] = np.inf
        pts[axis][1060 + k :: 83] = -np.inf
        pts[axis][1090 + k :: 79] = np.float32(3e38)  # finite, but overflows once rotated
    T = np.eye(4)
    T[:3, :3] = [[0.0, -1.0, 0.0], [1.0, 0.0, 0.0], [0.0, 0.0, 1.0]]  # zeros meet inf: NaN
    T[:3, 3] = [0.21, -0.03, 0.38]
    msg = roundtrip(pointcloud(0, pts))
    got = decode_to_base_cm(msg, T, 0.01, 327.0)
    R = (T[:3, :3] / 0.01).astype(np.float32)
    t = (T[:3, 3] / 0.01).astype(np.float32)
    cp = cloud_points(msg)
    with np.errstate(all="ignore"):
        ref = _to_base_cm_numpy(cp, cp.dtype.names, R, t, np.float32(32700.0))
    np.testing.assert_array_equal(got, ref)
    finite = np.isfinite(pts["x"]) & np.isfinite(pts["y"]) & np.isfinite(pts["z"])
    small = finite & (np.abs(pts["x"]) < 1e30) & (np.abs(pts["y"]) < 1e30)
    assert 0 < got.shape[0] <= int(small.sum()) < pts.shape[0]
    assert got[:, 3].min() >= 0 and got[:, 3].max() <= 32767
