"""Direct readers of ROS1 ``sensor_msgs/PointCloud2``, ``sensor_msgs/Joy`` and
``people_msgs/People`` bytes (``nav_msgs/Odometry``: ``odometry_wire``).

A generic deserialiser copies a scan's payload (about 600 kB for a VLP-16 at 0.2 deg) and
builds a Python object per field description, per person and per tag; ingestion needs a few
fields and a view of the payload. The ROS1 wire layout of each md5 below is fixed, so those
are read in place; any other md5 goes through the generic deserialiser.
"""

from __future__ import annotations

import struct
from dataclasses import dataclass

import numpy as np

POINTCLOUD2_MD5 = "1158d486dd51d683ce2f1be655c3c181"
JOY_MD5 = "5a9ea5f83505693b71e785041e67a8bb"
PEOPLE_MD5 = "18722f4b8db20cc2369740732357847b"
_U32 = struct.Struct("<I")
_STAMP = struct.Struct("<II")  # header: seq (u32) is first, then stamp sec, nsec
_HW = struct.Struct("<II")  # height, width
_FIELD_TAIL = struct.Struct("<IBI")  # PointField offset, datatype, count
_STEPS = struct.Struct("<?II")  # is_bigendian, point_step, row_step
_PERSON = struct.Struct("<7d")  # position x y z, velocity x y z, reliability


class WireError(ValueError):
    """Message bytes that do not hold the message type they claim to."""


@dataclass(frozen=True)
class WireField:
    """One ``sensor_msgs/PointField``."""

    name: str
    offset: int  # bytes from the start of a point
    datatype: int  # PointField datatype constant
    count: int


@dataclass(frozen=True)
class WireCloud:
    """The parts of a PointCloud2 that decoding reads (the attributes ``cloud_points`` uses)."""

    stamp_ns: int  # header stamp; 0 when unset
    frame_id: str
    height: int
    width: int
    fields: tuple[WireField, ...]
    is_bigendian: bool
    point_step: int  # bytes
    row_step: int  # bytes
    data: np.ndarray  # uint8 view into the message bytes (no copy)


def _string(raw: memoryview, off: int) -> tuple[str, int]:
    (n,) = _U32.unpack_from(raw, off)
    off += 4
    if off + n > len(raw):
        msg = f"string of {n} bytes at offset {off} runs past the message ({len(raw)} bytes)"
        raise WireError(msg)
    return str(raw[off : off + n], "utf-8"), off + n


def _header(raw: memoryview) -> tuple[int, str, int]:
    sec, nsec = _STAMP.unpack_from(raw, 4)
    frame_id, off = _string(raw, 12)
    return sec * 1_000_000_000 + nsec, frame_id, off


def parse_pointcloud2(raw: bytes | memoryview) -> WireCloud:
    """A serialised PointCloud2 (md5 ``POINTCLOUD2_MD5``) read in place; ``data`` is a view."""
    view = memoryview(raw)
    try:
        stamp_ns, frame_id, off = _header(view)
        height, width = _HW.unpack_from(view, off)
        (n_fields,) = _U32.unpack_from(view, off + 8)
        off += 12
        fields = []
        for _ in range(n_fields):
            name, off = _string(view, off)
            offset, datatype, count = _FIELD_TAIL.unpack_from(view, off)
            off += _FIELD_TAIL.size
            fields.append(WireField(name, offset, datatype, count))
        is_bigendian, point_step, row_step = _STEPS.unpack_from(view, off)
        (n_data,) = _U32.unpack_from(view, off + _STEPS.size)
        off += _STEPS.size + 4
    except struct.error as exc:
        msg = f"PointCloud2 message truncated ({len(view)} bytes): {exc}"
        raise WireError(msg) from None
    if off + n_data + 1 > len(view):  # the payload, then is_dense
        msg = f"PointCloud2 data of {n_data} bytes runs past the message ({len(view)} bytes)"
        raise WireError(msg)
    data = np.frombuffer(view, dtype=np.uint8, count=n_data, offset=off)
    return WireCloud(
        stamp_ns,
        frame_id,
        height,
        width,
        tuple(fields),
        is_bigendian,
        point_step,
        row_step,
        data,
    )


def parse_joy(raw: bytes | memoryview) -> tuple[int, np.ndarray, np.ndarray]:
    """(stamp_ns, axes float32, buttons int32) from a serialised Joy (md5 ``JOY_MD5``).

    The arrays are copies: they outlive the message bytes.
    """
    view = memoryview(raw)
    try:
        stamp_ns, _frame, off = _header(view)
        (n_axes,) = _U32.unpack_from(view, off)
        axes = np.frombuffer(view, dtype="<f4", count=n_axes, offset=off + 4)
        off += 4 + 4 * n_axes
        (n_buttons,) = _U32.unpack_from(view, off)
        buttons = np.frombuffer(view, dtype="<i4", count=n_buttons, offset=off + 4)
    except (struct.error, ValueError) as exc:
        msg = f"Joy message truncated ({len(view)} bytes): {exc}"
        raise WireError(msg) from None
    return stamp_ns, axes.astype(np.float32), buttons.astype(np.int32)


def parse_people(raw: bytes | memoryview) -> tuple[int, list[str], np.ndarray]:
    """(stamp_ns, names, (n, 4) float32 x, y, vx, vy) from a serialised People (md5
    ``PEOPLE_MD5``); tag names and tags are skipped."""
    view = memoryview(raw)
    names: list[str] = []
    xyv: list[tuple[float, float, float, float]] = []
    try:
        stamp_ns, _frame, off = _header(view)
        (n_people,) = _U32.unpack_from(view, off)
        off += 4
        for _ in range(n_people):
            name, off = _string(view, off)
            x, y, _z, vx, vy, _vz, _rel = _PERSON.unpack_from(view, off)
            off += _PERSON.size
            for _list in range(2):  # tagnames, tags
                (n_strings,) = _U32.unpack_from(view, off)
                off += 4
                for _ in range(n_strings):
                    (n,) = _U32.unpack_from(view, off)
                    off += 4 + n
            names.append(name)
            xyv.append((x, y, vx, vy))
    except struct.error as exc:
        msg = f"People message truncated ({len(view)} bytes): {exc}"
        raise WireError(msg) from None
    if off > len(view):
        msg = f"People message truncated ({len(view)} bytes, {off} needed)"
        raise WireError(msg)
    return stamp_ns, names, np.array(xyv, dtype=np.float32).reshape(-1, 4)
