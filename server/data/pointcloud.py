"""Decode sensor_msgs/PointCloud2 from its own layout description.

Never assumes a layout: the structured dtype is built from ``fields`` (name, offset, datatype,
count), ``point_step`` and ``is_bigendian``, so reordered fields, padding, extra fields and
big-endian clouds all decode. ``row_step`` padding between rows is honoured.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any, Protocol

import numpy as np
from numba import njit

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
    return _points(msg, cloud_dtype(msg.fields, int(msg.point_step), bool(msg.is_bigendian)))


def _points(msg: Any, dtype: np.dtype) -> np.ndarray:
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


@njit(cache=True, nogil=True)
def _to_base_cm_kernel(
    x: np.ndarray,
    y: np.ndarray,
    z: np.ndarray,
    inten: np.ndarray,
    has_intensity: bool,
    R: np.ndarray,
    t: np.ndarray,
    lim: np.float32,
    out: np.ndarray,
) -> int:
    """One pass over (possibly strided) little-endian fields; float32 arithmetic in the same
    order as the numpy path, so both give identical results. Returns the points kept.

    No separate finiteness test: a NaN or infinite x, y or z makes every transformed
    coordinate NaN or infinite, and ``abs(b) < lim`` is false for both."""
    r00, r01, r02 = R[0, 0], R[0, 1], R[0, 2]
    r10, r11, r12 = R[1, 0], R[1, 1], R[1, 2]
    r20, r21, r22 = R[2, 0], R[2, 1], R[2, 2]
    t0, t1, t2 = t[0], t[1], t[2]
    m = 0
    for k in range(x.shape[0]):
        xv, yv, zv = x[k], y[k], z[k]
        b0 = xv * r00 + r01 * yv + r02 * zv + t0
        b1 = xv * r10 + r11 * yv + r12 * zv + t1
        b2 = xv * r20 + r21 * yv + r22 * zv + t2
        if not (abs(b0) < lim and abs(b1) < lim and abs(b2) < lim):
            continue
        out[m, 0] = np.int16(np.rint(b0))
        out[m, 1] = np.int16(np.rint(b1))
        out[m, 2] = np.int16(np.rint(b2))
        out[m, 3] = np.int16(min(max(inten[k], 0), 32767)) if has_intensity else 0
        m += 1
    return m


def decode_to_base_cm(
    msg: Any, T_base_sensor: np.ndarray, scale_m: float, limit_m: float
) -> np.ndarray:
    """The cloud moved into base_link and quantised: (m, 4) int16 x, y, z in units of
    ``scale_m`` and intensity (clipped to 0..32767).

    Reads the fields straight from the message buffer (strided views, no float copy of the
    cloud); drops non-finite points and points beyond ``limit_m``. Little-endian float32
    x, y, z (the Velodyne driver's layout) take a compiled single pass; any other layout the
    vectorised numpy path, with identical results. For many clouds from one sensor,
    ``BaseCmDecoder`` gives the same without redoing the per-sensor work per cloud.
    """
    return BaseCmDecoder(T_base_sensor, scale_m, limit_m)(msg)


@dataclass(frozen=True)
class _Layout:
    dtype: np.dtype  # one point
    missing_axis: PointCloudError | None  # raised after the payload checks, as before
    compiled: bool  # little-endian float32 x, y, z and a plain numeric intensity, if any
    has_intensity: bool


class BaseCmDecoder:
    """``decode_to_base_cm`` for one sensor: the scaled transform is computed once, and the
    point dtype and path once per distinct layout (a bag's clouds share one), not per cloud."""

    def __init__(self, T_base_sensor: np.ndarray, scale_m: float, limit_m: float) -> None:
        T = np.asarray(T_base_sensor, dtype=np.float64)
        self.R = (T[:3, :3] / scale_m).astype(np.float32)
        self.t = (T[:3, 3] / scale_m).astype(np.float32)
        self.lim = np.float32(limit_m / scale_m)
        self._layouts: dict[tuple[Any, ...], _Layout] = {}

    def _layout(self, msg: Any) -> _Layout:
        fields = tuple((f.name, int(f.offset), int(f.datatype), int(f.count)) for f in msg.fields)
        key = (fields, int(msg.point_step), bool(msg.is_bigendian))
        layout = self._layouts.get(key)
        if layout is None:  # a bad description raises again for every cloud that has it
            dtype = cloud_dtype(msg.fields, key[1], key[2])
            names = dtype.names or ()
            try:
                _require_xyz(names)
            except PointCloudError as exc:
                layout = self._layouts[key] = _Layout(dtype, exc, False, False)
                return layout
            by_name = dtype.fields
            assert by_name is not None  # a structured dtype
            inten_dt = by_name["intensity"][0] if "intensity" in names else None
            f32 = np.dtype("<f4")
            compiled = all(by_name[a][0] == f32 for a in ("x", "y", "z")) and (
                inten_dt is None
                or (inten_dt.isnative and inten_dt.kind in "fiu" and not inten_dt.shape)
            )
            layout = self._layouts[key] = _Layout(dtype, None, compiled, inten_dt is not None)
        return layout

    def __call__(self, msg: Any) -> np.ndarray:
        layout = self._layout(msg)
        pts = _points(msg, layout.dtype)
        if layout.missing_axis is not None:
            raise PointCloudError(*layout.missing_axis.args)
        if not layout.compiled:
            return _to_base_cm_numpy(pts, layout.dtype.names or (), self.R, self.t, self.lim)
        out = np.empty((pts.shape[0], 4), dtype="<i2")
        x = pts["x"]
        inten = pts["intensity"] if layout.has_intensity else x
        m = _to_base_cm_kernel(
            x, pts["y"], pts["z"], inten, layout.has_intensity, self.R, self.t, self.lim, out
        )
        return out[:m]


def _to_base_cm_numpy(
    pts: np.ndarray, names: tuple[str, ...], R: np.ndarray, t: np.ndarray, lim: np.float32
) -> np.ndarray:
    finite = np.isfinite(pts["x"] + pts["y"] + pts["z"])
    if not finite.all():
        pts = pts[finite]
    xyz = [pts[a].astype(np.float32, copy=False) for a in ("x", "y", "z")]
    n = pts.shape[0]
    out = np.empty((n, 4), dtype="<i2")
    v = np.empty(n, dtype=np.float32)
    keep: np.ndarray | None = None
    for r in range(3):
        np.multiply(xyz[0], R[r, 0], out=v)
        v += R[r, 1] * xyz[1]
        v += R[r, 2] * xyz[2]
        v += t[r]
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
