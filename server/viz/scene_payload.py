"""One scenario's review layers: :class:`SceneData` and its compact JSON (``sidewalk.scene.v1``).

Everything is in the robot frame at t (REP 103: x forward, y left, z up; metres), the frame
the planners and the Hausdorff metric use, so the canvas and the 3-D view sit near the origin.

What the payload costs is bounded by design: it reads the database (scenario, scores, stored
paths) and slices the bag's memory-mapped arrays, nothing more. Layers that need a planner's
worth of work (detected people, about 0.3 s; move_base's costmap, about 50 ms) come from
:mod:`server.viz.layers`: embedded when already cached on disk, otherwise announced as
``"deferred"`` with the URL that computes them. The LiDAR window is read in one slice and
transformed with the same arithmetic as :func:`server.data.scenarios.build_scenario`.

The JSON wire format is :func:`payload_dict`'s (documented field by field on the route).
"""

from __future__ import annotations

import base64
import json
import math
import threading
import weakref
from collections import OrderedDict
from collections.abc import Callable, Sequence
from dataclasses import dataclass, fields
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numba as nb
import numpy as np
from numpy.typing import NDArray
from sqlalchemy import select as sa_select
from sqlalchemy.engine import Engine
from sqlmodel import Session, col, select

from server.data.bag_arrays import POINT_SCALE_M, BagArrays
from server.data.frames import interpolate_poses, poses_to_robot_frame, to_robot_frame
from server.db.models import Bag, Dataset, PlannerConfig, Scenario, Score
from server.eval.hausdorff_pair import HausdorffPair, hausdorff_pair
from server.eval.stored_paths import load_paths

if TYPE_CHECKING:  # a runtime import would compile numba kernels on the payload's import
    from server.planners.move_base import MoveBaseConfig

FORMAT = "sidewalk.scene.v1"
EPS_M = 1.0  # compliance threshold of the paper (m), as everywhere in the API
#: Default cap on LiDAR points per payload. A simulated VLP-16 at 2 deg gives about 55k points
#: in 2 s, a real one at 0.2 deg ten times more; past this cap every k-th point of each scan
#: is kept (``lidar.decimation`` says k), so a payload stays under about 1 MB.
MAX_POINTS = 120_000
_INT16_LIMIT_CM = 32767  # quantised coordinates: int16 centimetres, +-327.67 m


class SceneError(LookupError):
    """The scenario (or its bag's arrays) cannot be found; the message says which."""


@dataclass(frozen=True)
class PeopleLayer:
    """People at t, robot frame at t."""

    xy_m: NDArray[np.float64]  # (P, 2)
    v_mps: NDArray[np.float64]  # (P, 2) velocity in the robot frame at t
    radius_m: NDArray[np.float64] | None  # (P,), None where the source has no size
    names: tuple[str, ...] = ()  # ground truth only: the simulator's person ids
    source: str = ""  # "detector" | "simulator ground truth"


@dataclass(frozen=True)
class PlanLayer:
    """One stored score of the scenario and, where stored, the path it was computed on."""

    planner: str
    planner_config_id: int
    config_hash: str
    label: str  # the planner's name, with "#<config id>" when it has several scored configs
    hausdorff_m: float  # inf for a failed plan
    frechet_m: float | None
    ade_m: float | None
    fde_m: float | None
    status: str  # "ok" | "partial" | "failed"
    reason: str
    duration_s: float
    n_path: int
    path_xy_m: NDArray[np.float64] | None  # (N, 2) float64, None when no path is stored
    pair: HausdorffPair | None  # a = the path, b = the demonstration


@dataclass(frozen=True)
class CostmapWindow:
    """Where move_base's costmap of this scenario lies (the grid itself is computed apart)."""

    origin_xy_m: tuple[float, float]  # lower-left corner of cell [0, 0]
    resolution_m: float
    shape_hw: tuple[int, int]
    planner_config_id: int | None  # the scored move_base config it follows; None: defaults


@dataclass(frozen=True)
class SceneData:
    """Everything the review views draw for one scenario (robot frame at t, metres)."""

    scenario_id: int
    bag_id: int
    bag_file: str
    dataset: str
    robot: str
    synthetic: bool
    has_lidar: bool
    t_s: float  # s since the bag's first odometry stamp
    t_ns: int
    history_s: float
    labels: tuple[str, ...]
    pose_odom: NDArray[np.float64]  # (3,) x, y, yaw of P_t in odom (the frame's origin)
    goal_xy_m: NDArray[np.float64]  # (2,)
    demo_xy_m: NDArray[np.float64]  # (M, 2) recorded poses t..t_g
    odom_history: NDArray[np.float64]  # (H, 4) dt_s (<= 0), x_m, y_m, yaw_rad
    points_xyz_m: NDArray[np.float32]  # (N, 3) LiDAR window, decimated by ``decimation``
    scan_offsets: NDArray[np.int64]  # (S + 1,) rows of each scan in points_xyz_m
    scan_dt_s: NDArray[np.float64]  # (S,) scan time minus t (<= 0)
    n_points_window: int  # points in the window before decimation
    decimation: int  # every k-th point of each scan is kept
    footprint_xy_m: NDArray[np.float64]  # (V, 2) robot polygon in base_link
    footprint_padded_xy_m: NDArray[np.float64]  # (V, 2) after costmap_2d padding
    plans: tuple[PlanLayer, ...]
    people_truth: PeopleLayer | None  # simulator ground truth (synthetic bags only)
    camera_topics: tuple[str, ...]
    costmap_window: CostmapWindow
    # What the disk caches of server.viz.layers are keyed by (no second query for them).
    bag_sha256: str = ""
    bag_params_hash: str = ""
    odom_index: int = 0
    people_detected: PeopleLayer | None = None  # filled by server.viz.layers when wanted


# --------------------------------------------------------------------------- array access
class _ArraysCache:
    """A few open BagArrays (memory maps, parsed meta.json), keyed by folder and meta mtime.

    Opening the maps costs about 1 ms a file, more than slicing a window out of them; the
    mtime in the key drops a folder that a re-ingest replaced.
    """

    def __init__(self, size: int = 8) -> None:
        self.size = size
        self._items: OrderedDict[tuple[str, int], BagArrays] = OrderedDict()
        self._lock = threading.Lock()

    def get(self, folder: Path) -> BagArrays:
        try:
            key = (str(folder), (folder / "meta.json").stat().st_mtime_ns)
        except OSError as exc:
            msg = f"{folder}: bag arrays missing ({exc}); re-ingest the bag"
            raise SceneError(msg) from exc
        with self._lock:
            arrays = self._items.get(key)
            if arrays is not None:
                self._items.move_to_end(key)
                return arrays
        arrays = BagArrays(folder)
        with self._lock:
            self._items[key] = arrays
            while len(self._items) > self.size:
                self._items.popitem(last=False)
        return arrays


_arrays = _ArraysCache()


def open_arrays(folder: Path) -> BagArrays:
    """The (cached) arrays of one ingested bag."""
    return _arrays.get(folder)


@nb.njit(cache=True, nogil=True)
def _points_to_robot(
    raw: NDArray[np.int16],
    counts: NDArray[np.int64],
    rel: NDArray[np.float64],
    scale: float,
) -> NDArray[np.float32]:
    """int16 cm points in base_link at each scan -> float32 m in the robot frame at t.

    ``rel`` is (S, 4) cos, sin, tx, ty of each scan's base_link in the robot frame at t.
    """
    out = np.empty((raw.shape[0], 3), dtype=np.float32)
    k = 0
    for s in range(counts.shape[0]):
        c, sn, tx, ty = rel[s, 0], rel[s, 1], rel[s, 2], rel[s, 3]
        for _ in range(counts[s]):
            px = np.float32(raw[k, 0]) * np.float32(scale)
            py = np.float32(raw[k, 1]) * np.float32(scale)
            out[k, 0] = c * px - sn * py + tx
            out[k, 1] = sn * px + c * py + ty
            out[k, 2] = np.float32(raw[k, 2]) * np.float32(scale)
            k += 1
    return out


def lidar_window(
    arrays: BagArrays, odom_index: int, history_s: float
) -> tuple[NDArray[np.float32], NDArray[np.int64], NDArray[np.float64]]:
    """The scans of the ``history_s`` before odometry pose ``odom_index``, robot frame at t.

    Returns (N, 3) float32 x, y, z, the (S + 1,) row offsets of the scans and their (S,)
    times relative to t. Same window (``t - history_s < t_scan <= t``) and the same planar
    motion compensation as ``build_scenario`` (odometry interpolated at each scan), with each
    scan's two transforms composed into one: equal to it to float32 rounding (< 1e-5 m).
    """
    empty = (
        np.zeros((0, 3), np.float32),
        np.zeros(1, np.int64),
        np.zeros(0, np.float64),
    )
    if not arrays.meta.get("has_lidar", False):
        return empty
    t_all = arrays.odom_t_ns
    t_ns = int(t_all[odom_index])
    t_from = t_ns - round(history_s * 1e9)
    rng = arrays.scan_indices(t_from, t_ns)
    if not len(rng):
        return empty
    t_scans = arrays.scan_t_ns[rng.start : rng.stop]
    # Interpolating on the bracketing stretch of odometry only gives the poses a whole-bag
    # interpolation gives, without unwrapping the bag's every yaw per request.
    lo = max(int(np.searchsorted(t_all, t_scans[0], side="right")) - 1, 0)
    hi = min(int(np.searchsorted(t_all, t_scans[-1], side="left")) + 1, t_all.shape[0])
    pose_t = np.array(arrays.poses[odom_index], dtype=np.float64)
    pose_scan = interpolate_poses(t_scans, t_all[lo:hi], np.asarray(arrays.poses[lo:hi]))
    rel = np.empty((pose_scan.shape[0], 4), dtype=np.float64)
    rel[:, 0] = np.cos(pose_scan[:, 2] - pose_t[2])
    rel[:, 1] = np.sin(pose_scan[:, 2] - pose_t[2])
    rel[:, 2:] = to_robot_frame(pose_scan[:, :2], pose_t)
    offsets = np.asarray(arrays.scan_offsets[rng.start : rng.stop + 1], dtype=np.int64)
    raw = np.asarray(arrays.points_raw[offsets[0] : offsets[-1]])
    pts = _points_to_robot(raw, np.diff(offsets), rel, POINT_SCALE_M)
    return pts, offsets - offsets[0], (t_scans - t_ns) * 1e-9


def decimate(
    points: NDArray[np.float32], offsets: NDArray[np.int64], max_points: int
) -> tuple[NDArray[np.float32], NDArray[np.int64], int]:
    """Every k-th point of each scan so that at most about ``max_points`` remain; returns k."""
    n = points.shape[0]
    if max_points <= 0:
        msg = f"max_points must be > 0 (got {max_points})"
        raise ValueError(msg)
    if n <= max_points:
        return points, offsets, 1
    k = math.ceil(n / max_points)
    keep = np.concatenate(
        [np.arange(offsets[i], offsets[i + 1], k) for i in range(offsets.shape[0] - 1)]
    ).astype(np.int64)
    new_offsets = np.searchsorted(keep, offsets, side="left").astype(np.int64)
    return points[keep], new_offsets, k


@dataclass(frozen=True)
class _Truth:
    """A bag's ground-truth people arrays, loaded once (``BagArrays.people_at`` reloads)."""

    t_ns: NDArray[np.int64]
    offsets: NDArray[np.int64]
    rows: NDArray[np.float32]  # (Q, 5) id, x, y, vx, vy in odom
    names: tuple[str, ...]


_truths: weakref.WeakKeyDictionary[BagArrays, _Truth | None] = weakref.WeakKeyDictionary()


def _truth_of(arrays: BagArrays) -> _Truth | None:
    if arrays in _truths:
        return _truths[arrays]
    truth = None
    if (arrays.folder / "people_t_ns.npy").is_file():
        truth = _Truth(
            t_ns=np.load(arrays.folder / "people_t_ns.npy"),
            offsets=np.load(arrays.folder / "people_offsets.npy"),
            rows=np.load(arrays.folder / "people.npy"),
            names=tuple(arrays.meta["people_names"]),
        )
    _truths[arrays] = truth
    return truth


def _people_truth(arrays: BagArrays, t_ns: int, pose: NDArray[np.float64]) -> PeopleLayer | None:
    """The simulator's people nearest ``t_ns`` (the rule of ``BagArrays.people_at``)."""
    truth = _truth_of(arrays)
    if truth is None:
        return None
    t = truth.t_ns
    i = int(np.clip(np.searchsorted(t, t_ns), 0, len(t) - 1))
    if i > 0 and abs(int(t[i - 1]) - t_ns) < abs(int(t[i]) - t_ns):
        i -= 1
    rows = truth.rows[truth.offsets[i] : truth.offsets[i + 1]].astype(np.float64)
    c, s = math.cos(pose[2]), math.sin(pose[2])
    v = np.column_stack([c * rows[:, 3] + s * rows[:, 4], -s * rows[:, 3] + c * rows[:, 4]])
    return PeopleLayer(
        xy_m=to_robot_frame(rows[:, 1:3], pose),
        v_mps=v,
        radius_m=None,
        names=tuple(truth.names[int(k)] for k in rows[:, 0]),
        source="simulator ground truth",
    )


# ------------------------------------------------------------------------------- loading
def move_base_config(stored: dict[str, Any] | None) -> MoveBaseConfig:
    """move_base's config from a stored PlannerConfig.config (unknown keys ignored, so a
    config stored by an older version still gives its costmap), or the defaults."""
    from server.planners.move_base import MoveBaseConfig

    if not stored:
        return MoveBaseConfig()
    names = {f.name for f in fields(MoveBaseConfig)}
    return MoveBaseConfig(**{k: v for k, v in stored.items() if k in names})


def _costmap_window(
    goal_xy: NDArray[np.float64], configs: Sequence[PlannerConfig]
) -> CostmapWindow:
    from server.planners.costmap import costmap_window

    # The newest scored move_base config, as server.viz.layers.costmap_png draws it.
    mine = [c for c in configs if c.planner == "move_base"]
    pc = max(mine, key=lambda c: (c.created_at, c.id or 0)) if mine else None
    cfg = move_base_config(pc.config if pc is not None else None)
    origin, shape = costmap_window(goal_xy, cfg)
    return CostmapWindow(
        origin_xy_m=origin,
        resolution_m=cfg.resolution_m,
        shape_hw=shape,
        planner_config_id=pc.id if pc is not None else None,
    )


@dataclass(frozen=True)
class _ScenarioRow:
    """The columns of a scenario, its bag and dataset that a scene needs."""

    id: int
    t_s: float
    labels: list[str]
    odom_index: int
    goal_index: int
    bag_id: int
    file_name: str
    robot: str
    synthetic: bool
    has_lidar: bool
    history_s: float
    arrays_dir: str
    sha256: str
    params_hash: str
    dataset: str


def load_scene(
    engine: Engine, home: Path, scenario_id: int, *, max_points: int = MAX_POINTS
) -> SceneData:
    """The layers of one scenario that cost no computation (see the module docstring)."""
    from server.planners.costmap import footprint_for

    with Session(engine) as session:
        # Columns, not whole rows: a Bag row parses its JSON columns (ingest parameters...).
        found = session.execute(
            sa_select(
                col(Scenario.id),
                col(Scenario.t_s),
                col(Scenario.labels),
                col(Scenario.odom_index),
                col(Scenario.goal_index),
                col(Bag.id),
                col(Bag.file_name),
                col(Bag.robot),
                col(Bag.synthetic),
                col(Bag.has_lidar),
                col(Bag.history_s),
                col(Bag.arrays_dir),
                col(Bag.sha256),
                col(Bag.params_hash),
                col(Dataset.name),
            )
            .join(Bag, col(Scenario.bag_id) == col(Bag.id))
            .join(Dataset, col(Bag.dataset_id) == col(Dataset.id))
            .where(col(Scenario.id) == scenario_id)
        ).first()
        if found is None:
            msg = f"no scenario with id {scenario_id}"
            raise SceneError(msg)
        row = _ScenarioRow(*found)
        scored = session.exec(
            select(Score, PlannerConfig)
            .join(PlannerConfig, col(Score.planner_config_id) == col(PlannerConfig.id))
            .where(Score.scenario_id == scenario_id)
            .order_by(col(PlannerConfig.planner), col(PlannerConfig.id))
        ).all()
        paths = load_paths(session, scenario_id)
    bag = row  # the bag's columns, by their own names
    arrays = open_arrays(home / bag.arrays_dir)
    pose = np.array(arrays.poses[row.odom_index], dtype=np.float64)
    t_ns = int(arrays.odom_t_ns[row.odom_index])
    demo = to_robot_frame(np.asarray(arrays.poses[row.odom_index : row.goal_index + 1, :2]), pose)
    goal = demo[-1].copy()
    t_from = t_ns - round(bag.history_s * 1e9)
    h0 = int(np.searchsorted(arrays.odom_t_ns, t_from, side="left"))
    hist = poses_to_robot_frame(np.asarray(arrays.poses[h0 : row.odom_index + 1]), pose)
    dt = (arrays.odom_t_ns[h0 : row.odom_index + 1] - t_ns) * 1e-9
    points, offsets, scan_dt = lidar_window(arrays, row.odom_index, bag.history_s)
    n_window = int(points.shape[0])
    points, offsets, k = decimate(points, offsets, max_points)

    per_planner: dict[str, int] = {}
    for _, pc in scored:
        per_planner[pc.planner] = per_planner.get(pc.planner, 0) + 1
    plans = []
    for sc, pc in scored:
        assert pc.id is not None
        path = paths.get(pc.id)
        pair = hausdorff_pair(path, demo) if path is not None and path.shape[0] else None
        plans.append(
            PlanLayer(
                planner=pc.planner,
                planner_config_id=pc.id,
                config_hash=pc.config_hash,
                label=pc.planner if per_planner[pc.planner] == 1 else f"{pc.planner}#{pc.id}",
                hausdorff_m=sc.hausdorff,
                frechet_m=sc.frechet,
                ade_m=sc.ade,
                fde_m=sc.fde,
                status=sc.status,
                reason=sc.reason,
                duration_s=sc.duration_s,
                n_path=sc.n_path,
                path_xy_m=path,
                pair=pair,
            )
        )
    fp = footprint_for(bag.robot)
    return SceneData(
        scenario_id=row.id,
        bag_id=row.bag_id,
        bag_file=row.file_name,
        dataset=row.dataset,
        robot=bag.robot,
        synthetic=bag.synthetic,
        has_lidar=bag.has_lidar,
        t_s=row.t_s,
        t_ns=t_ns,
        history_s=bag.history_s,
        labels=tuple(row.labels),
        pose_odom=pose,
        goal_xy_m=goal,
        demo_xy_m=demo,
        odom_history=np.column_stack([dt, hist]),
        points_xyz_m=points,
        scan_offsets=offsets,
        scan_dt_s=scan_dt,
        n_points_window=n_window,
        decimation=k,
        footprint_xy_m=np.asarray(fp.polygon_m, dtype=np.float64),
        footprint_padded_xy_m=fp.padded_m,
        plans=tuple(plans),
        people_truth=_people_truth(arrays, t_ns, pose),
        camera_topics=tuple(arrays.meta.get("cameras", [])),
        costmap_window=_costmap_window(goal, [pc for _, pc in scored]),
        bag_sha256=bag.sha256,
        bag_params_hash=bag.params_hash,
        odom_index=row.odom_index,
    )


# --------------------------------------------------------------------------- serialising
def _finite(v: float | None) -> float | None:
    return None if v is None or not math.isfinite(v) else float(v)


def _xy(a: NDArray[np.floating[Any]], digits: int = 4) -> list[list[float]]:
    return np.round(np.asarray(a, dtype=np.float64), digits).tolist()


_DTYPES = {"float32": np.dtype("<f4"), "int16": np.dtype("<i2")}


def typed_array(a: NDArray[Any], dtype: str, *, scale_m: float | None = None) -> dict[str, Any]:
    """A typed array on the wire: ``{"dtype", "shape", "b64"[, "scale_m"]}``, the base64 of
    the little-endian, row-major bytes (``new Float32Array`` / ``Int16Array`` over them);
    ``scale_m`` multiplies integer values into metres."""
    arr = np.ascontiguousarray(a, dtype=_DTYPES[dtype])
    out: dict[str, Any] = {
        "dtype": dtype,
        "shape": list(arr.shape),
        "b64": base64.b64encode(arr.tobytes()).decode("ascii"),
    }
    if scale_m is not None:
        out["scale_m"] = scale_m
    return out


@nb.njit(cache=True, nogil=True)
def _quantise(
    points: NDArray[np.float32], offsets: NDArray[np.int64], limit: int
) -> tuple[NDArray[np.int16], NDArray[np.int64]]:
    out = np.empty((points.shape[0], 3), dtype=np.int16)
    new_offsets = np.zeros_like(offsets)
    k = 0
    for s in range(offsets.shape[0] - 1):
        for i in range(offsets[s], offsets[s + 1]):
            x = np.rint(points[i, 0] * np.float32(100.0))
            y = np.rint(points[i, 1] * np.float32(100.0))
            z = np.rint(points[i, 2] * np.float32(100.0))
            if abs(x) <= limit and abs(y) <= limit and abs(z) <= limit:
                out[k, 0], out[k, 1], out[k, 2] = x, y, z
                k += 1
        new_offsets[s + 1] = k
    return out[:k], new_offsets


def quantise_points(
    points: NDArray[np.float32], offsets: NDArray[np.int64]
) -> tuple[NDArray[np.int16], NDArray[np.int64]]:
    """(N, 3) metres -> int16 centimetres (rounded); points beyond +-327 m are dropped
    (clipping would move them), and the scan offsets are recounted."""
    return _quantise(points, offsets, _INT16_LIMIT_CM)


def _people_json(layer: PeopleLayer) -> list[dict[str, Any]]:
    out = []
    for i in range(layer.xy_m.shape[0]):
        item: dict[str, Any] = {
            "x_m": round(float(layer.xy_m[i, 0]), 4),
            "y_m": round(float(layer.xy_m[i, 1]), 4),
            "vx_mps": round(float(layer.v_mps[i, 0]), 4),
            "vy_mps": round(float(layer.v_mps[i, 1]), 4),
            "radius_m": None if layer.radius_m is None else round(float(layer.radius_m[i]), 4),
        }
        if layer.names:
            item["name"] = layer.names[i]
        out.append(item)
    return out


def _pair_json(pair: HausdorffPair) -> dict[str, Any]:
    return {
        "distance_m": pair.distance_m,
        "path_xy_m": list(pair.xy_a),  # full float64 precision: |path - demo| == hausdorff
        "demo_xy_m": list(pair.xy_b),
        "path_index": pair.index_a,
        "demo_index": pair.index_b,
        "direction": "path_to_demo" if pair.direction == "a_to_b" else "demo_to_path",
    }


def payload_dict(
    data: SceneData,
    *,
    url_for: Callable[[str, int], str],
    costmap: dict[str, Any] | None = None,
) -> dict[str, Any]:
    """The JSON-ready payload. ``url_for(kind, id)`` gives the URL of the endpoints that
    compute deferred layers (kinds ``people``, ``costmap``, ``camera``, ``view3d``);
    ``costmap`` is the ready costmap layer (from :mod:`server.viz.layers`) or None."""
    sid = data.scenario_id
    lidar = None
    if data.has_lidar:
        q, offsets = quantise_points(data.points_xyz_m, data.scan_offsets)
        lidar = {
            "n_points": int(q.shape[0]),
            "n_points_window": data.n_points_window,
            "n_scans": int(offsets.shape[0] - 1),
            "decimation": data.decimation,
            "xyz": typed_array(q, "int16", scale_m=0.01),
            "scan_offsets": offsets.tolist(),
            "scan_dt_s": np.round(data.scan_dt_s, 4).tolist(),
        }
    if data.people_detected is not None:
        detected: dict[str, Any] = {
            "status": "ready",
            "source": data.people_detected.source,
            "items": _people_json(data.people_detected),
        }
    else:
        detected = {"status": "deferred", "url": url_for("people", sid), "items": None}
    cw = data.costmap_window
    costmap_out: dict[str, Any] = {
        "status": "deferred",
        "url": url_for("costmap", sid),
        "origin_xy_m": list(cw.origin_xy_m),
        "resolution_m": cw.resolution_m,
        "shape_hw": list(cw.shape_hw),
        "planner_config_id": cw.planner_config_id,
        "png_data_url": None,
    }
    if costmap is not None:
        costmap_out.update(costmap)
    plans = []
    for p in data.plans:
        plans.append(
            {
                "planner": p.planner,
                "planner_config_id": p.planner_config_id,
                "config_hash": p.config_hash,
                "label": p.label,
                "hausdorff_m": _finite(p.hausdorff_m),
                "frechet_m": _finite(p.frechet_m),
                "ade_m": _finite(p.ade_m),
                "fde_m": _finite(p.fde_m),
                "compliant": p.hausdorff_m <= EPS_M,
                "status": p.status,
                "reason": p.reason,
                "duration_s": p.duration_s,
                "n_path": p.n_path,
                "path_stored": p.path_xy_m is not None,
                "path_xy": None if p.path_xy_m is None else typed_array(p.path_xy_m, "float32"),
                "hausdorff_pair": None if p.pair is None else _pair_json(p.pair),
            }
        )
    return {
        "format": FORMAT,
        "synthetic": data.synthetic,
        "frame": "robot frame at t (REP 103: x forward, y left, z up), metres",
        "scenario": {
            "id": sid,
            "bag_id": data.bag_id,
            "bag": data.bag_file,
            "dataset": data.dataset,
            "robot": data.robot,
            "t_s": data.t_s,
            "t_ns": data.t_ns,
            "history_s": data.history_s,
            "has_lidar": data.has_lidar,
            "labels": list(data.labels),
            "pose_odom": data.pose_odom.tolist(),
        },
        "eps_m": EPS_M,
        "robot": {
            "footprint_xy_m": _xy(data.footprint_xy_m),
            "footprint_padded_xy_m": _xy(data.footprint_padded_xy_m),
        },
        "goal_xy_m": _xy(data.goal_xy_m[None, :])[0],
        "demo_xy": typed_array(data.demo_xy_m, "float32"),
        "odom_history": typed_array(data.odom_history, "float32"),
        "lidar": lidar,
        "people_detected": detected,
        "people_truth": None
        if data.people_truth is None
        else {
            "source": data.people_truth.source,
            "items": _people_json(data.people_truth),
        },
        "costmap": costmap_out,
        "plans": plans,
        "camera": {"topics": list(data.camera_topics), "url": url_for("camera", sid)}
        if data.camera_topics
        else None,
        "view3d_url": url_for("view3d", sid),
    }


_SPLICE = "\x00b64:{}\x00"  # a placeholder no real string holds (NUL is escaped by json)


def payload_bytes(payload: dict[str, Any]) -> bytes:
    """Compact UTF-8 JSON (no spaces; NaN and inf never occur, see :func:`_finite`).

    The large base64 strings are spliced in after encoding: base64 needs no JSON escaping,
    and json's per-character escape scan of half a megabyte costs more than the rest.
    """
    big: list[str] = []

    def hold(obj: Any) -> Any:
        if isinstance(obj, dict):
            if isinstance(obj.get("b64"), str) and len(obj["b64"]) > 4096:
                big.append(obj["b64"])
                return {**obj, "b64": _SPLICE.format(len(big) - 1)}
            return {k: hold(v) for k, v in obj.items()}
        if isinstance(obj, list) and obj and isinstance(obj[0], dict):
            return [hold(v) for v in obj]
        return obj

    text = json.dumps(hold(payload), separators=(",", ":"), allow_nan=False).encode()
    for i, b64 in enumerate(big):
        marker = json.dumps(_SPLICE.format(i)).encode()
        text = text.replace(marker, b'"' + b64.encode("ascii") + b'"', 1)
    return text
