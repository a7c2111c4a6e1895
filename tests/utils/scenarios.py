"""Hand-made ``Scenario`` objects from 2-D obstacle geometry, with simulated LiDAR.

Usage::

    sc = make_scenario(
        (10.0, 0.0),                                   # goal in the robot frame at t (m)
        walls=[((2.0, -3.0), (2.0, -0.5))],            # segments ((x0, y0), (x1, y1)), m
        boxes=[(5.0, 1.0, 0.6, 0.4)],                  # axis-aligned (cx, cy, size_x, size_y)
        people=[(4.0, -1.0, 0.0, 1.2)],                # (x, y, vx, vy) at t, m and m/s
        robot="jackal", n_scans=20,
    )

Everything is in the robot frame at t (x forward, y left). Scans are taken at
``scan_dt_s = -history_s + k·history_s/n_scans`` (the last one at 0). The robot drives
straight along +x at ``robot_vx_mps`` (so it was at ``x = vx·dt`` at scan time dt <= 0);
``odom_history_robot`` records that motion at 20 Hz. A person seen at scan time dt stands at
``(x + vx·dt, y + vy·dt)``: moving people leave a trail of past positions in the window.

LiDAR: a VLP-16-like sensor at the robot's base_link position at scan time, mounted
``sensor_height_m`` above ground (default per robot: 0.38 Jackal, 0.86 Spot), 16 rings from
-15 deg to +15 deg, ``h_res_deg`` azimuth steps. Each beam returns the nearest 2-D hit if the
beam's height there lies within [0, obstacle height] (walls ``wall_height_m``, boxes
``box_height_m``, people ``person_height_m``, people are circles of ``person_radius_m``), else
the ground (z = 0) if a downward beam reaches it first within ``max_range_m``, else nothing.
Points are (x, y, z, intensity) float32 with z from base_link (ground ~ 0).
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from server.data.scenarios import Scenario

SENSOR_HEIGHT_M = {"jackal": 0.38, "spot": 0.86}
VLP16_ELEVATIONS_DEG = tuple(range(-15, 16, 2))

Segment = tuple[tuple[float, float], tuple[float, float]]


def box_segments(cx: float, cy: float, sx: float, sy: float) -> list[Segment]:
    """The four sides of an axis-aligned box centred at (cx, cy) with sizes (sx, sy)."""
    x0, x1, y0, y1 = cx - sx / 2, cx + sx / 2, cy - sy / 2, cy + sy / 2
    c = [(x0, y0), (x1, y0), (x1, y1), (x0, y1)]
    return [(c[i], c[(i + 1) % 4]) for i in range(4)]


def _ray_segments(origin: np.ndarray, dirs: np.ndarray, segs: np.ndarray) -> np.ndarray:
    """(A, S) distance along each unit ray to each segment (inf where missed)."""
    if segs.shape[0] == 0:
        return np.full((dirs.shape[0], 0), np.inf)
    a, b = segs[:, 0, :], segs[:, 1, :]
    e = b - a  # (S, 2)
    w = a - origin  # (S, 2)
    den = dirs[:, None, 0] * e[None, :, 1] - dirs[:, None, 1] * e[None, :, 0]  # (A, S)
    with np.errstate(divide="ignore", invalid="ignore"):
        t = (w[None, :, 0] * e[None, :, 1] - w[None, :, 1] * e[None, :, 0]) / den
        u = (w[None, :, 0] * dirs[:, None, 1] - w[None, :, 1] * dirs[:, None, 0]) / den
    ok = (np.abs(den) > 1e-12) & (t > 1e-9) & (u >= 0.0) & (u <= 1.0)
    return np.where(ok, t, np.inf)


def _ray_circles(origin: np.ndarray, dirs: np.ndarray, circles: np.ndarray) -> np.ndarray:
    """(A, C) distance along each unit ray to each circle (x, y, r) (inf where missed)."""
    if circles.shape[0] == 0:
        return np.full((dirs.shape[0], 0), np.inf)
    f = origin - circles[:, :2]  # (C, 2)
    bq = dirs @ f.T  # (A, C)
    cq = (f**2).sum(axis=1) - circles[:, 2] ** 2
    disc = bq**2 - cq[None, :]
    with np.errstate(invalid="ignore"):
        t = -bq - np.sqrt(disc)
    return np.where((disc >= 0) & (t > 1e-9), t, np.inf)


def simulate_scan(
    sensor_xy: np.ndarray,
    segs: np.ndarray,
    seg_height_m: np.ndarray,
    circles: np.ndarray,
    circle_height_m: np.ndarray,
    *,
    sensor_height_m: float,
    h_res_deg: float = 1.0,
    elevations_deg: Sequence[float] = VLP16_ELEVATIONS_DEG,
    max_range_m: float = 30.0,
) -> np.ndarray:
    """(n, 4) float32 points x, y, z, intensity seen from ``sensor_xy`` (robot frame at t)."""
    az = np.deg2rad(np.arange(0.0, 360.0, h_res_deg))
    dirs = np.column_stack([np.cos(az), np.sin(az)])
    o = np.asarray(sensor_xy, dtype=np.float64)
    d = np.concatenate([_ray_segments(o, dirs, segs), _ray_circles(o, dirs, circles)], axis=1)
    heights = np.concatenate([seg_height_m, circle_height_m])
    if d.shape[1]:
        j = np.argmin(d, axis=1)
        r_hit = d[np.arange(d.shape[0]), j]
        h_hit = heights[j]
    else:
        r_hit = np.full(az.shape[0], np.inf)
        h_hit = np.zeros(az.shape[0])
    out = []
    for e in np.deg2rad(np.asarray(elevations_deg, dtype=np.float64)):
        tan_e = np.tan(e)
        r_ground = sensor_height_m / -tan_e if tan_e < 0 else np.inf
        z_hit = sensor_height_m + r_hit * tan_e
        hit = np.isfinite(r_hit) & (z_hit >= 0.0) & (z_hit <= h_hit) & (r_hit <= max_range_m)
        ground = ~hit & (r_ground < np.minimum(r_hit, max_range_m))
        r = np.where(hit, r_hit, np.where(ground, r_ground, 0.0))
        z = np.where(hit, z_hit, 0.0)
        keep = hit | ground
        pts = np.column_stack([o[0] + r * dirs[:, 0], o[1] + r * dirs[:, 1], z, np.ones_like(r)])[
            keep
        ]
        out.append(pts)
    return np.vstack(out).astype(np.float32)


def make_scenario(
    goal_robot: Sequence[float],
    *,
    walls: Sequence[Segment] = (),
    boxes: Sequence[tuple[float, float, float, float]] = (),
    people: Sequence[tuple[float, float, float, float]] = (),
    robot: str = "jackal",
    n_scans: int = 20,
    history_s: float = 2.0,
    robot_vx_mps: float = 0.0,
    h_res_deg: float = 1.0,
    wall_height_m: float = 2.0,
    box_height_m: float = 1.0,
    person_height_m: float = 1.7,
    person_radius_m: float = 0.25,
    sensor_height_m: float | None = None,
    demo_robot: np.ndarray | None = None,
    scenario_id: int | None = None,
) -> Scenario:
    """A ``Scenario`` with simulated scans of the given geometry (see the module docstring).

    ``demo_robot`` defaults to the straight segment (0, 0) -> goal sampled every 0.1 m.
    """
    goal = np.asarray(goal_robot, dtype=np.float64)
    segs_l: list[Segment] = [tuple(map(tuple, s)) for s in walls]  # type: ignore[misc]
    heights = [wall_height_m] * len(segs_l)
    for b in boxes:
        segs_l += box_segments(*b)
        heights += [box_height_m] * 4
    segs = np.asarray(segs_l, dtype=np.float64).reshape(-1, 2, 2)
    seg_h = np.asarray(heights, dtype=np.float64)
    ppl = np.asarray(people, dtype=np.float64).reshape(-1, 4)
    z_sensor = SENSOR_HEIGHT_M[robot] if sensor_height_m is None else sensor_height_m
    scan_dt = -history_s + (np.arange(n_scans) + 1) * history_s / n_scans
    scans = []
    for dt in scan_dt:
        circles = np.column_stack(
            [
                ppl[:, 0] + ppl[:, 2] * dt,
                ppl[:, 1] + ppl[:, 3] * dt,
                np.full(len(ppl), person_radius_m),
            ]
        )
        scans.append(
            simulate_scan(
                np.array([robot_vx_mps * dt, 0.0]),
                segs,
                seg_h,
                circles,
                np.full(len(ppl), person_height_m),
                sensor_height_m=z_sensor,
                h_res_deg=h_res_deg,
            )
        )
    t_hist = np.linspace(-history_s, 0.0, int(round(history_s * 20)) + 1)
    hist = np.column_stack(
        [
            t_hist,
            robot_vx_mps * t_hist,
            np.zeros_like(t_hist),
            np.zeros_like(t_hist),
            np.full_like(t_hist, robot_vx_mps),
        ]
    )
    if demo_robot is None:
        n = max(int(np.ceil(np.linalg.norm(goal) / 0.1)), 1) + 1
        demo_robot = np.linspace(0.0, 1.0, n)[:, None] * goal[None, :]
    return Scenario(
        id=scenario_id,
        bag_id=None,
        robot=robot,
        t_s=history_s,
        t_ns=int(history_s * 1e9),
        pose_odom=np.zeros(3),
        goal_odom=goal.copy(),
        goal_robot=goal,
        demo_robot=np.asarray(demo_robot, dtype=np.float64),
        odom_history_robot=hist,
        scans_robot=tuple(scans),
        scan_dt_s=scan_dt.astype(np.float64),
        has_lidar=True,
        history_s=history_s,
        synthetic=True,
    )
