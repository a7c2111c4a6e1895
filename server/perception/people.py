"""People from a scenario's 2 s of VLP-16 scans: leg/torso clusters, pairing, tracking.

A stand-in for the ROS people pipeline of planners.md §2 (``leg_detector`` ->
``people_velocity_tracker`` -> ``/people``), built for 3-D scans instead of one planar laser:

1. Per scan, two horizontal slices: legs (z 0.1-0.6 m) and torso (z 0.9-1.5 m), z from base_link.
2. Each slice is segmented into connected components (KDTree pairs + csgraph). The link
   distance grows with range, ``connection_threshold_m + connection_beam_steps * r * h_res``,
   because a VLP-16's neighbouring returns are ``r * h_res`` apart (0.17 m at 5 m for 2 deg),
   far more than the leg_detector's 0.06 m for a dense planar laser.
3. Width (extent across the line of sight, which loses at most one beam step of the object),
   depth and straightness filters: legs 0.05-0.25 m, torsos 0.3-0.6 m, no straight wall pieces
   at torso height (not at leg height: two legs side by side are nearly collinear).
   Leg-height clusters as wide as a torso are kept as a "body" (legs together, long coats, or
   the synthetic bags' cylinder people).
4. A person is a torso with leg-height support below it. Within ``legs_only_range_m`` (where
   a Jackal's top beam passes under the torso band) a leg pair or body suffices. Candidates with
   returns in the head-clear band (z 1.95-2.6 m) above them are trees, poles or walls; a track
   with any such detection is dropped, which also rejects trees too close to be seen above 2 m
   now but seen tall earlier in the window.
5. Association over the window (scans already share the robot frame at t, so static things stay
   put): constant-velocity prediction, Hungarian assignment gated by ``max_meas_jump_m``. The
   velocity is the least-squares slope of position vs time over the track; the position is that
   fit evaluated at t (dt = 0).

Deviations from the ROS pipeline: no random-forest leg classifier (there is no training data
here; the geometric filters replace it) and no Kalman filter (a batch least-squares fit over the
whole window is what a 2 s scenario allows and is deterministic).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy.optimize import linear_sum_assignment
from scipy.sparse import coo_matrix
from scipy.sparse.csgraph import connected_components
from scipy.spatial import KDTree

from server.data.scenarios import Scenario


@dataclass(frozen=True)
class Person:
    """One detected person, robot frame at t."""

    x_m: float
    y_m: float
    vx_mps: float
    vy_mps: float
    radius_m: float


@dataclass(frozen=True)
class PeopleDetectorConfig:
    """Detector parameters. ROS values are leg_detector / people_velocity_tracker defaults."""

    leg_z_m: tuple[float, float] = (0.1, 0.6)  # m above base_link: the leg slice
    torso_z_m: tuple[float, float] = (0.9, 1.5)  # m: the torso slice
    head_clear_z_m: tuple[float, float] = (1.95, 2.6)  # m: returns here mean "not a person"
    max_range_m: float = 15.0  # m from the sensor; beyond, a 0.5 m torso gets < 1 return/ring
    h_res_deg: float = 2.0  # deg between azimuths (synthetic bags' VLP-16; SCAND ~0.2-0.4)
    connection_threshold_m: float = 0.06  # m, leg_detector connection_threshold
    connection_beam_steps: float = 1.5  # beam steps a gap may span inside one object
    min_points_per_group: int = 3  # leg_detector's 5 is for a dense planar laser
    leg_width_m: tuple[float, float] = (0.05, 0.25)  # m, one leg
    torso_width_m: tuple[float, float] = (0.3, 0.6)  # m, torso (and legs-together "body")
    width_tolerance_m: float = 0.05  # m, range noise and leg swing
    max_depth_m: float = 0.45  # m along the line of sight; more is an oblique wall
    max_straightness: float = 0.12  # minor/major std of a straight piece; arcs are ~0.3
    shape_min_beams: int = 4  # straightness is judged only with this many azimuths
    leg_torso_offset_m: float = 0.4  # m between a torso and the legs under it
    leg_pair_separation_m: float = 0.6  # m between two legs of one person in one scan
    legs_only_range_m: float = 2.0  # m; a Jackal's +15 deg beam reaches z 0.9 m at 1.94 m
    centroid_to_centre: float = math.pi / 4  # radii from a cylinder's visible-arc centroid
    max_meas_jump_m: float = 0.75  # m, leg_detector max_meas_jump (gate per association)
    track_timeout_s: float = 1.0  # s, people_velocity_tracker ~timeout
    no_observation_timeout_s: float = 0.5  # s, leg_detector: tracks unseen longer are not output
    min_track_detections: int = 3  # detections before a track is reported
    tall_detections_to_reject: int = 1  # head-clear hits that make a track a pole/tree
    min_velocity_span_s: float = 0.3  # s of track needed to fit a velocity (else 0)
    radius_m: tuple[float, float] = (0.2, 0.35)  # m, clip of the reported person radius

    def __post_init__(self) -> None:
        for name in (
            "leg_z_m",
            "torso_z_m",
            "head_clear_z_m",
            "leg_width_m",
            "torso_width_m",
            "radius_m",
        ):
            lo, hi = getattr(self, name)
            if not lo < hi:
                msg = f"{name} must be (low, high) with low < high (got {(lo, hi)})"
                raise ValueError(msg)
        for name in ("max_range_m", "h_res_deg", "max_meas_jump_m", "track_timeout_s"):
            if not getattr(self, name) > 0:
                msg = f"{name} must be > 0 (got {getattr(self, name)})"
                raise ValueError(msg)
        if self.min_points_per_group < 1 or self.min_track_detections < 1:
            raise ValueError("min_points_per_group and min_track_detections must be >= 1")


@dataclass(frozen=True)
class Clusters:
    """Connected components of one slice; per-cluster arrays of length k."""

    labels: np.ndarray  # (n,) cluster of each point
    count: np.ndarray  # (k,) points
    centroid_xy: np.ndarray  # (k, 2) robot frame at t
    range_m: np.ndarray  # (k,) centroid distance from the viewpoint
    width_m: np.ndarray  # (k,) extent across the line of sight
    depth_m: np.ndarray  # (k,) extent along it
    straightness: np.ndarray  # (k,) minor/major standard deviation
    beams: np.ndarray  # (k,) distinct azimuths


@dataclass(frozen=True)
class ScanDetections:
    """Person candidates of one scan."""

    xy: np.ndarray  # (m, 2) robot frame at t
    width_m: np.ndarray  # (m,)
    tall: np.ndarray  # (m,) bool: returns in the head-clear band above it


def cluster_slice(xy: np.ndarray, view_xy: np.ndarray, config: PeopleDetectorConfig) -> Clusters:
    """Range-adaptive connected components of 2-D points seen from ``view_xy``."""
    n = xy.shape[0]
    step = math.radians(config.h_res_deg)
    rel = xy - view_xy
    r = np.hypot(rel[:, 0], rel[:, 1])
    # Rings stacked on one azimuth put several returns on (almost) the same 2-D spot: link
    # 1 cm cells (members are 1.4 cm apart at most, well inside the 6 cm threshold) instead of
    # points, which divides the pair count by the square of the stacking.
    cell = np.floor(xy / 0.01).astype(np.int64)
    key = (cell[:, 0] << 32) ^ (cell[:, 1] & 0xFFFFFFFF)
    _, first, inverse = np.unique(key, return_index=True, return_inverse=True)
    pairs = _linked_pairs(
        xy[first], r[first], config.connection_threshold_m, config.connection_beam_steps * step
    )
    m = first.shape[0]
    graph = coo_matrix((np.ones(len(pairs)), (pairs[:, 0], pairs[:, 1])), shape=(m, m))
    k, cell_labels = connected_components(graph, directed=False)
    labels = cell_labels[inverse.reshape(-1)] if n else np.zeros(0, dtype=np.int32)
    count = np.bincount(labels, minlength=k).astype(np.float64)
    cx = np.bincount(labels, rel[:, 0], minlength=k) / np.maximum(count, 1)
    cy = np.bincount(labels, rel[:, 1], minlength=k) / np.maximum(count, 1)
    rc = np.hypot(cx, cy)
    ux, uy = cx / np.maximum(rc, 1e-9), cy / np.maximum(rc, 1e-9)
    dx, dy = rel[:, 0] - cx[labels], rel[:, 1] - cy[labels]
    across = dx * -uy[labels] + dy * ux[labels]
    along = dx * ux[labels] + dy * uy[labels]
    width = _label_range(across, labels, k)
    depth = _label_range(along, labels, k)
    sxx = np.bincount(labels, dx * dx, minlength=k) / np.maximum(count, 1)
    syy = np.bincount(labels, dy * dy, minlength=k) / np.maximum(count, 1)
    sxy = np.bincount(labels, dx * dy, minlength=k) / np.maximum(count, 1)
    half_tr, det = (sxx + syy) / 2, sxx * syy - sxy * sxy
    disc = np.sqrt(np.maximum(half_tr**2 - det, 0.0))
    lam_max, lam_min = half_tr + disc, np.maximum(half_tr - disc, 0.0)
    straight = np.sqrt(lam_min / np.maximum(lam_max, 1e-12))
    # Rings share azimuths, so returns stacked in z count once towards the shape test.
    az_bin = np.round(np.arctan2(rel[:, 1], rel[:, 0]) / (0.5 * step)).astype(np.int64)
    beams = np.bincount(np.unique(np.column_stack([labels, az_bin]), axis=0)[:, 0], minlength=k)
    return Clusters(
        labels, count, np.column_stack([cx, cy]) + view_xy, rc, width, depth, straight, beams
    )


def _linked_pairs(xy: np.ndarray, r: np.ndarray, base_m: float, per_m: float) -> np.ndarray:
    """Pairs (i, j) with ||xy_i - xy_j|| <= base_m + per_m * min(r_i, r_j).

    The radius grows with range, so one query at the largest radius would pair every dense
    wall point with hundreds of others. Instead: range bands, each queried with its own upper
    radius over the points at or beyond its start (both ends of a pair whose nearer end lies in
    the band are there), keeping the pairs whose nearer end is in the band.
    """
    if xy.shape[0] < 2:
        return np.zeros((0, 2), dtype=np.int64)
    edges = [0.0, 2.0, 4.0, 6.0, 9.0, 13.0, float(r.max()) + 1e-9]
    out = []
    for lo, hi in zip(edges[:-1], edges[1:], strict=True):
        if lo >= hi:
            continue
        idx = np.flatnonzero(r >= lo)
        if idx.size < 2:
            continue
        local = KDTree(xy[idx]).query_pairs(base_m + per_m * hi, output_type="ndarray")
        if not local.size:
            continue
        pi, pj = idx[local[:, 0]], idx[local[:, 1]]
        r_near = np.minimum(r[pi], r[pj])
        d = np.hypot(xy[pi, 0] - xy[pj, 0], xy[pi, 1] - xy[pj, 1])
        keep = (r_near >= lo) & (r_near < hi) & (d <= base_m + per_m * r_near)
        out.append(np.column_stack([pi[keep], pj[keep]]))
    return np.concatenate(out) if out else np.zeros((0, 2), dtype=np.int64)


def _label_range(values: np.ndarray, labels: np.ndarray, k: int) -> np.ndarray:
    hi = np.full(k, -np.inf)
    lo = np.full(k, np.inf)
    np.maximum.at(hi, labels, values)
    np.minimum.at(lo, labels, values)
    return np.where(np.isfinite(hi), hi - lo, 0.0)


def _width_ok(c: Clusters, lo: float, hi: float, config: PeopleDetectorConfig) -> np.ndarray:
    # The outermost returns of an object W wide are between W - one beam step and W apart.
    lost = c.range_m * math.radians(config.h_res_deg)
    tol = config.width_tolerance_m
    return (c.width_m >= lo - lost - tol) & (c.width_m <= hi + tol)


def _shape_ok(c: Clusters, config: PeopleDetectorConfig, *, straight_test: bool) -> np.ndarray:
    straight = (c.beams >= config.shape_min_beams) & (c.straightness < config.max_straightness)
    straight &= straight_test
    return (
        (c.count >= config.min_points_per_group)
        & (c.depth_m <= config.max_depth_m)
        & (c.range_m <= config.max_range_m)
        & ~straight
    )


def _estimated_width(c: Clusters, idx: np.ndarray, config: PeopleDetectorConfig) -> np.ndarray:
    half_step = 0.5 * c.range_m[idx] * math.radians(config.h_res_deg)
    return c.width_m[idx] + half_step


def detect_in_scan(
    points: np.ndarray, view_xy: np.ndarray, config: PeopleDetectorConfig
) -> ScanDetections:
    """Person candidates in one scan ((n, >=3) x, y, z robot frame at t; sensor at ``view_xy``)."""
    # Beyond max_range nothing is reported, and far points would inflate the link radius.
    xy_all = np.asarray(points[:, :2], dtype=np.float64)
    near = np.hypot(*(xy_all - view_xy).T) <= config.max_range_m + 1.0
    z = points[near, 2]
    xy = xy_all[near]
    leg_in = (z >= config.leg_z_m[0]) & (z <= config.leg_z_m[1])
    torso_in = (z >= config.torso_z_m[0]) & (z <= config.torso_z_m[1])
    legs = cluster_slice(xy[leg_in], view_xy, config)
    torsos = cluster_slice(xy[torso_in], view_xy, config)

    leg_ok = _shape_ok(legs, config, straight_test=False) & _width_ok(
        legs, config.leg_width_m[0], config.torso_width_m[1], config
    )
    leg_idx = np.flatnonzero(leg_ok)
    is_leg = legs.width_m[leg_idx] <= config.leg_width_m[1] + config.width_tolerance_m
    torso_idx = np.flatnonzero(
        _shape_ok(torsos, config, straight_test=True)
        & _width_ok(torsos, config.torso_width_m[0], config.torso_width_m[1], config)
    )

    out_xy: list[np.ndarray] = []
    out_w: list[np.ndarray] = []
    used = np.zeros(len(leg_idx), dtype=bool)
    if len(torso_idx) and len(leg_idx):
        leg_tree = KDTree(legs.centroid_xy[leg_idx])
        support = leg_tree.query_ball_point(
            torsos.centroid_xy[torso_idx], config.leg_torso_offset_m
        )
        has = np.array([len(s) > 0 for s in support])
        for j in np.flatnonzero(has):
            used[support[j]] = True
        if has.any():
            leg_mean = np.array(
                [
                    legs.centroid_xy[leg_idx[s]].mean(axis=0)
                    for s, h in zip(support, has, strict=True)
                    if h
                ]
            )
            out_xy.append(0.5 * (torsos.centroid_xy[torso_idx[has]] + leg_mean))
            out_w.append(_estimated_width(torsos, torso_idx[has], config))
    close = ~used & (legs.range_m[leg_idx] <= config.legs_only_range_m)
    body = close & ~is_leg
    if body.any():
        out_xy.append(legs.centroid_xy[leg_idx[body]])
        out_w.append(_estimated_width(legs, leg_idx[body], config))
    single = np.flatnonzero(close & is_leg)
    if len(single) >= 2:
        pts = legs.centroid_xy[leg_idx[single]]
        pairs = KDTree(pts).query_pairs(config.leg_pair_separation_m, output_type="ndarray")
        taken = np.zeros(len(single), dtype=bool)
        for a, b in pairs:  # a handful of legs within 2 m: greedy is enough
            if not (taken[a] or taken[b]):
                taken[a] = taken[b] = True
                out_xy.append(((pts[a] + pts[b]) / 2)[None, :])
                out_w.append(np.array([np.hypot(*(pts[a] - pts[b])) + 0.15]))
    if not out_xy:
        return ScanDetections(np.zeros((0, 2)), np.zeros(0), np.zeros(0, dtype=bool))
    cand = np.concatenate(out_xy)
    width = np.clip(np.concatenate(out_w), *config.torso_width_m)
    # The visible arc's centroid sits in front of the body's centre.
    rel = cand - view_xy
    rel_n = rel / np.maximum(np.hypot(rel[:, 0], rel[:, 1]), 1e-9)[:, None]
    cand = cand + rel_n * (config.centroid_to_centre * width / 2)[:, None]
    high = (z >= config.head_clear_z_m[0]) & (z <= config.head_clear_z_m[1])
    if high.any():
        hits = KDTree(xy[high]).query_ball_point(cand, width / 2 + 0.15, return_length=True)
        tall = np.asarray(hits) > 0
    else:
        tall = np.zeros(len(cand), dtype=bool)
    return ScanDetections(cand, width, tall)


def scan_viewpoints(scenario: Scenario) -> np.ndarray:
    """(S, 2) robot position at each scan's time, robot frame at t (odometry interpolated)."""
    hist = scenario.odom_history_robot
    dt = np.asarray(scenario.scan_dt_s, dtype=np.float64)
    if hist.shape[0] == 0:
        return np.zeros((len(dt), 2))
    order = np.argsort(hist[:, 0], kind="stable")
    t, x, y = hist[order, 0], hist[order, 1], hist[order, 2]
    return np.column_stack([np.interp(dt, t, x), np.interp(dt, t, y)])


@dataclass
class _Track:
    t_s: list[float]
    xy: list[np.ndarray]
    width_m: list[float]
    tall: int

    def predict(self, t_s: float) -> np.ndarray:
        v = _fit(np.array(self.t_s[-5:]), np.array(self.xy[-5:]), 0.15)[1]
        return self.xy[-1] + v * (t_s - self.t_s[-1])


def _fit(t_s: np.ndarray, xy: np.ndarray, min_span_s: float) -> tuple[np.ndarray, np.ndarray]:
    """Least-squares position at t = 0 and velocity; velocity 0 over too short a span."""
    if len(t_s) < 2 or t_s.max() - t_s.min() < min_span_s:
        return xy.mean(axis=0), np.zeros(2)
    a = np.column_stack([np.ones_like(t_s), t_s])
    coef, *_ = np.linalg.lstsq(a, xy, rcond=None)
    return coef[0], coef[1]


def track_people(
    detections: list[ScanDetections], dt_s: np.ndarray, config: PeopleDetectorConfig
) -> list[Person]:
    """Associate per-scan candidates over the window; persons at dt = 0 (the scenario time)."""
    tracks: list[_Track] = []
    for i in np.argsort(dt_s, kind="stable"):
        t, det = float(dt_s[i]), detections[i]
        live = [k for k, tr in enumerate(tracks) if t - tr.t_s[-1] <= config.track_timeout_s]
        matched = np.zeros(len(det.xy), dtype=bool)
        if live and len(det.xy):
            pred = np.array([tracks[k].predict(t) for k in live])
            cost = np.hypot(*(pred[:, None, :] - det.xy[None, :, :]).transpose(2, 0, 1))
            rows, cols = linear_sum_assignment(cost)
            for r, c in zip(rows, cols, strict=True):
                if cost[r, c] <= config.max_meas_jump_m:
                    tr = tracks[live[r]]
                    tr.t_s.append(t)
                    tr.xy.append(det.xy[c])
                    tr.width_m.append(float(det.width_m[c]))
                    tr.tall += int(det.tall[c])
                    matched[c] = True
        for c in np.flatnonzero(~matched):
            tracks.append(_Track([t], [det.xy[c]], [float(det.width_m[c])], int(det.tall[c])))
    t_last = float(dt_s.max()) if len(dt_s) else 0.0
    people: list[Person] = []
    for tr in tracks:
        if (
            len(tr.t_s) < config.min_track_detections
            or tr.tall >= config.tall_detections_to_reject
            or t_last - tr.t_s[-1] > config.no_observation_timeout_s
        ):
            continue
        t_arr, xy_arr = np.array(tr.t_s), np.array(tr.xy)
        pos, v = _fit(t_arr, xy_arr, config.min_velocity_span_s)
        if not np.any(v):  # static or too short: hold the latest position
            pos = xy_arr[-3:].mean(axis=0)
        radius = float(np.clip(np.median(tr.width_m) / 2, *config.radius_m))
        people.append(Person(float(pos[0]), float(pos[1]), float(v[0]), float(v[1]), radius))
    people.sort(key=lambda p: (round(math.hypot(p.x_m, p.y_m), 6), p.x_m, p.y_m))
    return people


def detect_people(scenario: Scenario, config: PeopleDetectorConfig | None = None) -> list[Person]:
    """People in the scenario's LiDAR window: robot frame at t, velocities in m/s."""
    config = config or PeopleDetectorConfig()
    if not scenario.has_lidar or not scenario.scans_robot:
        return []
    views = scan_viewpoints(scenario)
    dets = [
        detect_in_scan(np.asarray(p), v, config)
        for p, v in zip(scenario.scans_robot, views, strict=True)
    ]
    return track_people(dets, np.asarray(scenario.scan_dt_s, dtype=np.float64), config)
