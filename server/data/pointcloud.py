"""Decode sensor_msgs/PointCloud2 from its own layout description.

Never assumes a layout: the structured dtype is built from ``fields`` (name, offset, datatype,
count), ``point_step`` and ``is_bigendian``, so reordered fields, padding, extra fields and
big-endian clouds all decode. ``row_step`` padding between rows is honoured.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any, Protocol

import numpy as np

# sensor_msgs/PointField datatype constants -> numpy base type.
POINTFIELD_DTYPES: dict[int, str] = {
    1: "i1",
    2: "u1",
    3: "i2",
    4: "u2",
    5: "i4",
    6: "u4",
    7: "f4",
    8: "f8",
}


class PointCloudError(ValueError):
    """A PointCloud2 whose description or payload is inconsistent."""


class PointFieldLike(Protocol):
    name: str
    offset: int
    datatype: int
    count: int


def cloud_dtype(fields: Sequence[PointFieldLike], point_step: int, is_bigendian: bool) -> np.dtype:
    """A structured dtype (itemsize ``point_step``) describing one point."""
    order = ">" if is_bigendian else "<"
    names, formats, offsets = [], [], []
    for f in fields:
        base = POINTFIELD_DTYPES.get(int(f.datatype))
        if base is None:
            msg = f"field '{f.name}' has unknown PointField datatype {f.datatype}"
            raise PointCloudError(msg)
        count = max(int(f.count), 1)
        fmt = f"{order}{base}" if count == 1 else (f"{order}{base}", (count,))
        if int(f.offset) + np.dtype(f"{order}{base}").itemsize * count > point_step:
            msg = f"field '{f.name}' (offset {f.offset}) does not fit in point_step {point_step}"
            raise PointCloudError(msg)
        names.append(f.name)
        formats.append(fmt)
        offsets.append(int(f.offset))
    return np.dtype(
        {"names": names, "formats": formats, "offsets": offsets, "itemsize": point_step}
    )


def cloud_points(msg: Any) -> np.ndarray:
    """The cloud as a structured array (one row per point, any layout)."""
    dtype = cloud_dtype(msg.fields, int(msg.point_step), bool(msg.is_bigendian))
    width, height = int(msg.width), int(msg.height)
    point_step, row_step = int(msg.point_step), int(msg.row_step)
    data = np.asarray(msg.data, dtype=np.uint8)
    n = width * height
    if n == 0:
        return np.zeros(0, dtype=dtype)
    if row_step < width * point_step:
        msg_ = f"row_step {row_step} < width {width} x point_step {point_step}"
        raise PointCloudError(msg_)
    if data.size < (height - 1) * row_step + width * point_step:
        msg_ = f"data has {data.size} bytes, expected {height * row_step} for {height} row(s)"
        raise PointCloudError(msg_)
    if row_step == width * point_step:
        flat = data[: n * point_step]
    else:
        if data.size < height * row_step:  # the last row may omit its trailing padding
            data = np.concatenate([data, np.zeros(height * row_step - data.size, np.uint8)])
        rows = np.lib.stride_tricks.as_strided(
            data, shape=(height, row_step), strides=(row_step, 1)
        )
        flat = np.ascontiguousarray(rows[:, : width * point_step]).reshape(-1)
    return np.frombuffer(np.ascontiguousarray(flat).data, dtype=dtype, count=n)


def _require_xyz(names: tuple[str, ...]) -> None:
    for axis in ("x", "y", "z"):
        if axis not in names:
            msg = f"PointCloud2 has no '{axis}' field (fields: {', '.join(names) or 'none'})"
            raise PointCloudError(msg)


def decode_xyzi(msg: Any) -> np.ndarray:
    """(N, 4) float32 x, y, z, intensity in the cloud's frame; non-finite points dropped.

    Intensity is 0 where the cloud has no ``intensity`` field.
    """
    pts = cloud_points(msg)
    names = pts.dtype.names or ()
    _require_xyz(names)
    out = np.empty((pts.shape[0], 4), dtype=np.float32)
    out[:, 0] = pts["x"]
    out[:, 1] = pts["y"]
    out[:, 2] = pts["z"]
    out[:, 3] = pts["intensity"] if "intensity" in names else 0.0
    # One pass: x + y + z is finite exactly when all three are.
    finite = np.isfinite(out[:, 0] + out[:, 1] + out[:, 2])
    return out if finite.all() else out[finite]


def decode_to_base_cm(
    msg: Any, T_base_sensor: np.ndarray, scale_m: float, limit_m: float
) -> np.ndarray:
    """The cloud moved into base_link and quantised: (m, 4) int16 x, y, z in units of
    ``scale_m`` and intensity (clipped to 0..32767).

    Reads the fields straight from the message buffer (strided views, no float copy of the
    cloud); drops non-finite points and points beyond ``limit_m``.
    """
    pts = cloud_points(msg)
    names = pts.dtype.names or ()
    _require_xyz(names)
    finite = np.isfinite(pts["x"] + pts["y"] + pts["z"])
    if not finite.all():
        pts = pts[finite]
    xyz = (pts["x"], pts["y"], pts["z"])
    n = pts.shape[0]
    R = np.asarray(T_base_sensor[:3, :3], dtype=np.float64) / scale_m
    t = np.asarray(T_base_sensor[:3, 3], dtype=np.float64) / scale_m
    out = np.empty((n, 4), dtype="<i2")
    v = np.empty(n, dtype=np.float32)
    keep: np.ndarray | None = None
    lim = limit_m / scale_m
    for r in range(3):
        np.multiply(xyz[0], np.float32(R[r, 0]), out=v)
        v += np.float32(R[r, 1]) * xyz[1]
        v += np.float32(R[r, 2]) * xyz[2]
        v += np.float32(t[r])
        if n and np.abs(v).max() >= lim:
            inside = np.abs(v) < lim
            keep = inside if keep is None else keep & inside
        np.rint(v, out=v)
        out[:, r] = v
    if "intensity" in names:
        np.clip(pts["intensity"], 0, 32767, out=out[:, 3], casting="unsafe")
    else:
        out[:, 3] = 0
    return out if keep is None else out[keep]
