"""The per-bag array store: what ingestion writes and everything downstream reads.

One folder per ingested bag under ``SIDEWALK_HOME/arrays``::

    meta.json          robot, frames, topics, counts, extrinsics, synthetic flag, parameters
    odom_t_ns.npy      int64 (N,)       odometry stamps
    odom.npy           float64 (N, 5)   x, y, yaw (odom frame; m, rad), v (m/s), omega (rad/s)
    scan_t_ns.npy      int64 (S,)       LiDAR scan stamps
    scan_offsets.npy   int64 (S + 1,)   row ranges of each scan in points.i16
    points.i16         int16 (P, 4)     x, y, z in centimetres in base_link, intensity (0-255);
                                        raw little-endian, memory-mapped
    joy_t_ns.npy, joy_axes.npy (K, A) float32 NaN-padded, joy_buttons.npy (K, B) int32
    camera_<i>_t_ns.npy            stamps of camera topic i (meta.json names the topics)
    people_t_ns.npy, people_offsets.npy, people.npy float32 (Q, 5) id, x, y, vx, vy (odom)
                                   synthetic ground truth only (``/sidewalk/people_gt``)

Points are appended while the bag streams, so memory stays bounded; a scenario's 2 s window
is two ``searchsorted`` calls and a slice of the memory map.
"""

from __future__ import annotations

import json
import shutil
from collections import deque
from collections.abc import Callable
from concurrent.futures import Future, ThreadPoolExecutor
from dataclasses import dataclass, field
from functools import cached_property
from pathlib import Path
from typing import Any, BinaryIO

import numpy as np

POINT_COLUMNS = 4  # x, y, z, intensity
POINTS_FILE = "points.i16"
# Centimetres in int16: half the bytes of float32, finer than a VLP-16's +-3 cm accuracy, and
# +-327 m of range (a VLP-16 reaches 100 m). Points beyond are dropped at ingest.
POINT_SCALE_M = 0.01
POINT_LIMIT_M = 327.0
# Scans queued for the decoding thread at most; each may keep its bag chunk (~1 MB) alive.
MAX_SCANS_IN_FLIGHT = 16


class BagArraysError(RuntimeError):
    """The array folder is missing or damaged."""


@dataclass
class BagArraysWriter:
    """Streams one bag's arrays into ``tmp_dir``; ``commit`` renames it into place."""

    tmp_dir: Path
    _points: BinaryIO | None = None
    n_points: int = 0
    scan_t_ns: list[int] = field(default_factory=list)
    scan_offsets: list[int] = field(default_factory=lambda: [0])
    odom_t_ns: list[int] = field(default_factory=list)
    odom_rows: list[tuple[float, float, float, float, float]] = field(default_factory=list)
    joy_t_ns: list[int] = field(default_factory=list)
    joy_axes: list[np.ndarray] = field(default_factory=list)
    joy_buttons: list[np.ndarray] = field(default_factory=list)
    camera_t_ns: dict[str, list[int]] = field(default_factory=dict)
    people_t_ns: list[int] = field(default_factory=list)
    people_offsets: list[int] = field(default_factory=lambda: [0])
    people_rows: list[np.ndarray] = field(default_factory=list)
    people_names: dict[str, int] = field(default_factory=dict)

    def __post_init__(self) -> None:
        self.tmp_dir.mkdir(parents=True, exist_ok=False)
        self._points = (self.tmp_dir / POINTS_FILE).open("wb")
        # Decoding kernels and file writes release the GIL: one worker thread decodes and
        # writes scans in order while the main thread reads the bag.
        self._io = ThreadPoolExecutor(max_workers=1)
        self._pending: deque[tuple[int, Future[int]]] = deque()
        self._decoded_one = False
        self.scan_errors: list[ValueError] = []

    def add_scan(self, t_ns: int, make_points: Callable[[], np.ndarray]) -> None:
        """Queue one scan. ``make_points()`` returns (n, 4) int16 x, y, z in centimetres in
        base_link and intensity; a ``ValueError`` from it skips the scan (see scan_errors)."""
        if self._decoded_one:
            fut = self._io.submit(self._decode_write, make_points)
        else:
            # Until one scan has decoded, decode here: the first decode pays one-off costs that
            # hold the GIL (numba loading its compiled kernel, ~0.5 s), which the calling
            # thread had better pay alone than while contending with the worker for the GIL.
            fut = Future()
            try:
                fut.set_result(self._decode_write(make_points))
                self._decoded_one = True
            except ValueError as exc:
                fut.set_exception(exc)
        self._pending.append((t_ns, fut))
        while len(self._pending) > MAX_SCANS_IN_FLIGHT:  # bounded memory
            self._collect_one()

    def _decode_write(self, make_points: Callable[[], np.ndarray]) -> int:
        block = np.ascontiguousarray(make_points(), dtype="<i2")
        assert self._points is not None
        self._points.write(block.data)
        return int(block.shape[0])

    def _collect_one(self) -> None:
        t_ns, fut = self._pending.popleft()
        try:
            n = fut.result()
        except ValueError as exc:  # an undecodable cloud: skip it, keep the reason
            self.scan_errors.append(exc)
            return
        self.n_points += n
        self.scan_t_ns.append(t_ns)
        self.scan_offsets.append(self.n_points)

    def add_odom(self, t_ns: int, x: float, y: float, yaw: float, v: float, w: float) -> None:
        self.odom_t_ns.append(t_ns)
        self.odom_rows.append((x, y, yaw, v, w))

    def add_joy(self, t_ns: int, axes: np.ndarray, buttons: np.ndarray) -> None:
        self.joy_t_ns.append(t_ns)
        self.joy_axes.append(np.asarray(axes, dtype=np.float32))
        self.joy_buttons.append(np.asarray(buttons, dtype=np.int32))

    def add_camera(self, topic: str, t_ns: int) -> None:
        self.camera_t_ns.setdefault(topic, []).append(t_ns)

    def add_people(self, t_ns: int, names: list[str], xyv: np.ndarray) -> None:
        """Ground-truth people at one instant: names and (n, 4) x, y, vx, vy in odom."""
        ids = np.array([self.people_names.setdefault(n, len(self.people_names)) for n in names])
        rows = np.column_stack([ids.astype(np.float32), np.asarray(xyv, np.float32).reshape(-1, 4)])
        self.people_rows.append(rows)
        self.people_t_ns.append(t_ns)
        self.people_offsets.append(self.people_offsets[-1] + len(names))

    def close(self) -> None:
        """Flush the pending writes (raising the first error) and close the points file."""
        try:
            while self._pending:
                self._collect_one()
        finally:
            self._io.shutdown(wait=True)
            if self._points is not None:
                self._points.close()
                self._points = None

    def finish(self, meta: dict[str, Any]) -> None:
        """Write the small arrays and ``meta.json`` (still in the temporary folder)."""
        self.close()
        d = self.tmp_dir
        order = np.argsort(np.asarray(self.odom_t_ns, dtype=np.int64), kind="stable")
        np.save(d / "odom_t_ns.npy", np.asarray(self.odom_t_ns, dtype=np.int64)[order])
        np.save(d / "odom.npy", np.asarray(self.odom_rows, dtype=np.float64).reshape(-1, 5)[order])
        np.save(d / "scan_t_ns.npy", np.asarray(self.scan_t_ns, dtype=np.int64))
        np.save(d / "scan_offsets.npy", np.asarray(self.scan_offsets, dtype=np.int64))
        if self.joy_t_ns:
            n_axes = max(a.size for a in self.joy_axes)
            n_btn = max((b.size for b in self.joy_buttons), default=0)
            axes = np.full((len(self.joy_axes), n_axes), np.nan, dtype=np.float32)
            buttons = np.zeros((len(self.joy_buttons), n_btn), dtype=np.int32)
            for i, (a, b) in enumerate(zip(self.joy_axes, self.joy_buttons, strict=True)):
                axes[i, : a.size] = a
                buttons[i, : b.size] = b
            np.save(d / "joy_t_ns.npy", np.asarray(self.joy_t_ns, dtype=np.int64))
            np.save(d / "joy_axes.npy", axes)
            np.save(d / "joy_buttons.npy", buttons)
        cameras = sorted(self.camera_t_ns)
        for i, topic in enumerate(cameras):
            np.save(d / f"camera_{i}_t_ns.npy", np.asarray(self.camera_t_ns[topic], dtype=np.int64))
        if self.people_t_ns:
            np.save(d / "people_t_ns.npy", np.asarray(self.people_t_ns, dtype=np.int64))
            np.save(d / "people_offsets.npy", np.asarray(self.people_offsets, dtype=np.int64))
            np.save(d / "people.npy", np.concatenate(self.people_rows).astype(np.float32))
        meta = {
            **meta,
            "cameras": cameras,
            "people_names": sorted(self.people_names, key=self.people_names.__getitem__),
            "n_points": self.n_points,
            "format": 1,
        }
        (d / "meta.json").write_text(json.dumps(meta, indent=1, sort_keys=True))

    def commit(self, final_dir: Path) -> None:
        """Move the finished folder to ``final_dir`` (replacing a stale one)."""
        if final_dir.exists():
            shutil.rmtree(final_dir)
        self.tmp_dir.rename(final_dir)

    def abort(self) -> None:
        """Remove everything written so far."""
        try:
            self.close()
        except OSError:
            pass  # the folder goes anyway
        shutil.rmtree(self.tmp_dir, ignore_errors=True)


class BagArrays:
    """Read access to one ingested bag's arrays (memory-mapped where large)."""

    def __init__(self, folder: Path) -> None:
        self.folder = folder
        meta_path = folder / "meta.json"
        if not meta_path.is_file():
            msg = f"{folder}: no meta.json (bag arrays missing or not fully written; re-ingest)"
            raise BagArraysError(msg)
        self.meta: dict[str, Any] = json.loads(meta_path.read_text())

    def _load(self, name: str) -> np.ndarray:
        path = self.folder / name
        if not path.is_file():
            msg = f"{path}: missing array file (re-ingest the bag)"
            raise BagArraysError(msg)
        return np.load(path, mmap_mode="r")

    @cached_property
    def odom_t_ns(self) -> np.ndarray:
        return np.asarray(self._load("odom_t_ns.npy"))

    @cached_property
    def odom(self) -> np.ndarray:
        """(N, 5) x, y, yaw, v, omega."""
        return np.asarray(self._load("odom.npy"))

    @property
    def poses(self) -> np.ndarray:
        """(N, 3) recorded odometry poses x, y, yaw."""
        return self.odom[:, :3]

    @cached_property
    def scan_t_ns(self) -> np.ndarray:
        return np.asarray(self._load("scan_t_ns.npy"))

    @cached_property
    def scan_offsets(self) -> np.ndarray:
        return np.asarray(self._load("scan_offsets.npy"))

    @cached_property
    def points_raw(self) -> np.ndarray:
        """(P, 4) int16 memory map of all scans' points (centimetres, intensity)."""
        n = int(self.meta["n_points"])
        path = self.folder / POINTS_FILE
        if n == 0:
            return np.zeros((0, POINT_COLUMNS), dtype="<i2")
        if not path.is_file() or path.stat().st_size != n * POINT_COLUMNS * 2:
            msg = f"{path}: size does not match meta.json ({n} points); re-ingest the bag"
            raise BagArraysError(msg)
        return np.memmap(path, dtype="<i2", mode="r", shape=(n, POINT_COLUMNS))

    def scan_indices(self, t_start_ns: int, t_end_ns: int) -> range:
        """Scans with ``t_start_ns < t <= t_end_ns``."""
        lo = int(np.searchsorted(self.scan_t_ns, t_start_ns, side="right"))
        hi = int(np.searchsorted(self.scan_t_ns, t_end_ns, side="right"))
        return range(lo, hi)

    def scan_points(self, i: int) -> np.ndarray:
        """(n, 4) float32 x, y, z (m) in base_link and intensity of scan ``i`` (a fresh array)."""
        raw = self.points_raw[self.scan_offsets[i] : self.scan_offsets[i + 1]]
        out = raw.astype(np.float32)
        out[:, :3] *= np.float32(POINT_SCALE_M)
        return out

    def camera_t_ns(self, topic: str) -> np.ndarray:
        """Stamps of one camera topic (its message index is the position in this array)."""
        cameras: list[str] = self.meta.get("cameras", [])
        if topic not in cameras:
            have = ", ".join(cameras) or "none"
            msg = f"{self.folder}: bag has no camera topic {topic} (has: {have})"
            raise BagArraysError(msg)
        return np.asarray(self._load(f"camera_{cameras.index(topic)}_t_ns.npy"))

    def people_at(self, t_ns: int) -> tuple[list[str], np.ndarray]:
        """Ground-truth people nearest ``t_ns`` (synthetic bags only).

        Returns names and (n, 4) x, y, vx, vy in odom.
        """
        if not (self.folder / "people_t_ns.npy").is_file():
            return [], np.zeros((0, 4), dtype=np.float32)
        t = self._load("people_t_ns.npy")
        i = int(np.clip(np.searchsorted(t, t_ns), 0, len(t) - 1))
        if i > 0 and abs(int(t[i - 1]) - t_ns) < abs(int(t[i]) - t_ns):
            i -= 1
        off = self._load("people_offsets.npy")
        rows = np.asarray(self._load("people.npy")[off[i] : off[i + 1]])
        names = self.meta["people_names"]
        return [names[int(k)] for k in rows[:, 0]], rows[:, 1:5].copy()
