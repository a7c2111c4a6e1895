"""Scenarios exactly as the paper defines them.

At time t the scenario S_t holds the previous ``history_s`` seconds of LiDAR scans and
odometry, expressed in the robot frame at t (x forward, y left, REP 103). The goal is the
first recorded odometry pose P_tg after t with ||P_t - P_tg|| >= ``goal_distance_m``
(Euclidean, recorded poses, no interpolation); the demonstration B^D_t is the recorded poses
from t to t_g inclusive. Where no such pose exists there is no scenario.

Scenario times: t_k = t_first_odom + history_s + k * stride_s, each snapped to the first
recorded odometry pose at or after t_k (so P_t is always a recorded pose).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from server.data.bag_arrays import BagArrays
from server.data.frames import interpolate_poses, poses_to_robot_frame, to_robot_frame


@dataclass(frozen=True)
class ScenarioParams:
    """Scenario extraction parameters (stored with every bag's scenarios)."""

    history_s: float = 2.0  # s of observations before t
    goal_distance_m: float = 10.0  # m, Euclidean, first recorded pose at least this far
    stride_s: float = 0.5  # s between consecutive scenario times

    def __post_init__(self) -> None:
        for name in ("history_s", "goal_distance_m", "stride_s"):
            if not getattr(self, name) > 0:
                msg = f"scenario parameter {name} must be > 0 (got {getattr(self, name)})"
                raise ValueError(msg)


def _first_far_index(
    xy: np.ndarray, starts: np.ndarray, dist_m: float, window: int = 512, batch: int = 256
) -> np.ndarray:
    """For each start i: the first j > i with ||xy[j] - xy[i]|| >= dist_m, else -1.

    Vectorised over blocks of ``batch`` starts x ``window`` candidate poses; a start whose
    window holds no such pose looks at the next window.
    """
    n = xy.shape[0]
    out = np.full(starts.shape[0], -1, dtype=np.int64)
    d2 = dist_m * dist_m
    offsets = np.arange(window)
    for b0 in range(0, starts.shape[0], batch):
        pending = np.arange(b0, min(b0 + batch, starts.shape[0]))
        lo = starts[pending] + 1
        while pending.size:
            idx = lo[:, None] + offsets[None, :]
            valid = idx < n
            d = ((xy[np.minimum(idx, n - 1)] - xy[starts[pending]][:, None, :]) ** 2).sum(axis=-1)
            hit = (d >= d2) & valid
            found = hit.any(axis=1)
            first = hit.argmax(axis=1)
            out[pending[found]] = idx[found, first[found]]
            more = ~found & (idx[:, -1] < n - 1)
            pending, lo = pending[more], lo[more] + window
    return out


@dataclass(frozen=True)
class ScenarioIndex:
    """Where a scenario sits in its bag's odometry arrays."""

    k: int
    odom_index: int
    goal_index: int


def extract_scenarios(
    t_ns: np.ndarray, poses: np.ndarray, params: ScenarioParams
) -> list[ScenarioIndex]:
    """All scenarios of one trajectory (recorded stamps (N,) and poses (N, 3))."""
    if t_ns.shape[0] < 2:
        return []
    t_first, t_last = int(t_ns[0]), int(t_ns[-1])
    t_begin = t_first + round(params.history_s * 1e9)
    if t_begin > t_last:
        return []
    stride_ns = round(params.stride_s * 1e9)
    t_query = np.arange(t_begin, t_last + 1, stride_ns, dtype=np.int64)
    idx = np.searchsorted(t_ns, t_query, side="left")
    idx = idx[idx < t_ns.shape[0]]
    # An odometry gap longer than the stride maps several times onto one pose: keep it once.
    idx = np.unique(idx)
    xy = np.ascontiguousarray(poses[:, :2], dtype=np.float64)
    goals = _first_far_index(xy, idx.astype(np.int64), float(params.goal_distance_m))
    keep = goals >= 0
    return [
        ScenarioIndex(k, int(i), int(j))
        for k, (i, j) in enumerate(zip(idx[keep], goals[keep], strict=True))
    ]


@dataclass(frozen=True)
class Scenario:
    """One scenario, ready for a planner. All geometry in the robot frame at t unless named."""

    id: int | None
    bag_id: int | None
    robot: str
    t_s: float  # seconds since the bag's first odometry stamp
    t_ns: int
    pose_odom: np.ndarray  # (3,) x, y, yaw of P_t
    goal_odom: np.ndarray  # (2,)
    goal_robot: np.ndarray  # (2,)
    demo_robot: np.ndarray  # (M, 2) recorded poses t..t_g
    odom_history_robot: np.ndarray  # (H, 5) dt_s (<= 0), x, y, yaw, v over the history window
    scans_robot: tuple[np.ndarray, ...]  # per scan (n, 4) x, y, z, intensity
    scan_dt_s: np.ndarray  # (S,) scan time minus t (<= 0)
    has_lidar: bool
    history_s: float
    labels: tuple[str, ...] = field(default_factory=tuple)
    synthetic: bool = False


def build_scenario(
    arrays: BagArrays,
    odom_index: int,
    goal_index: int,
    *,
    history_s: float,
    scenario_id: int | None = None,
    bag_id: int | None = None,
    labels: tuple[str, ...] = (),
    with_scans: bool = True,
) -> Scenario:
    """Assemble S_t from a bag's arrays (reads only the scans inside the history window)."""
    t_ns_all = arrays.odom_t_ns
    poses = arrays.poses
    t_ns = int(t_ns_all[odom_index])
    pose = np.array(poses[odom_index], dtype=np.float64)
    goal_odom = np.array(poses[goal_index, :2], dtype=np.float64)
    demo_robot = to_robot_frame(np.asarray(poses[odom_index : goal_index + 1, :2]), pose)
    t_from = t_ns - round(history_s * 1e9)
    h0 = int(np.searchsorted(t_ns_all, t_from, side="left"))
    hist = poses_to_robot_frame(np.asarray(poses[h0 : odom_index + 1]), pose)
    dt = (t_ns_all[h0 : odom_index + 1] - t_ns) * 1e-9
    odom_history = np.column_stack([dt, hist, arrays.odom[h0 : odom_index + 1, 3]])
    scans: list[np.ndarray] = []
    scan_dt: list[float] = []
    if with_scans and arrays.meta.get("has_lidar", False):
        rng = arrays.scan_indices(t_from, t_ns)
        if len(rng):
            t_scans = arrays.scan_t_ns[rng.start : rng.stop]
            T_scan = interpolate_poses(t_scans, t_ns_all, np.asarray(poses))
            for i, pose_scan in zip(rng, T_scan, strict=True):
                pts = arrays.scan_points(i)
                # base_link at scan time -> odom -> robot frame at t (planar motion assumed).
                c, s = np.cos(pose_scan[2]), np.sin(pose_scan[2])
                x_odom = c * pts[:, 0] - s * pts[:, 1] + pose_scan[0]
                y_odom = s * pts[:, 0] + c * pts[:, 1] + pose_scan[1]
                xy = to_robot_frame(np.column_stack([x_odom, y_odom]), pose)
                pts[:, 0], pts[:, 1] = xy[:, 0], xy[:, 1]
                scans.append(pts)
            scan_dt = list((t_scans - t_ns) * 1e-9)
    t0 = int(arrays.meta["t0_ns"])
    return Scenario(
        id=scenario_id,
        bag_id=bag_id,
        robot=str(arrays.meta["robot"]),
        t_s=(t_ns - t0) * 1e-9,
        t_ns=t_ns,
        pose_odom=pose,
        goal_odom=goal_odom,
        goal_robot=to_robot_frame(goal_odom[None, :], pose)[0],
        demo_robot=demo_robot,
        odom_history_robot=odom_history,
        scans_robot=tuple(scans),
        scan_dt_s=np.asarray(scan_dt, dtype=np.float64),
        has_lidar=bool(arrays.meta.get("has_lidar", False)),
        history_s=history_s,
        labels=labels,
        synthetic=bool(arrays.meta.get("synthetic", False)),
    )


def path_length_m(xy: np.ndarray) -> float:
    """Polyline length (m) of (N, 2) points."""
    if xy.shape[0] < 2:
        return 0.0
    return float(np.linalg.norm(np.diff(xy, axis=0), axis=1).sum())
