"""Vectorised 2D geometry shared by the simulator: ray casts, distances, polylines.

All functions take and return numpy arrays in one planar frame (the odom/world frame in this
package) and never loop over rays, segments or people in Python.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

NO_HIT = np.inf


class Obstacles(NamedTuple):
    """What a sensor can hit: wall segments and round things (trees, people), each with a
    height (m) and a material code (for intensity and colour)."""

    segs: np.ndarray  # (M, 4) x0 y0 x1 y1
    seg_height_m: np.ndarray  # (M,)
    seg_material: np.ndarray  # (M,)
    circles: np.ndarray  # (C, 3) x y radius
    circle_height_m: np.ndarray  # (C,)
    circle_material: np.ndarray  # (C,)


def cast_rays(
    origin_xy: np.ndarray, dirs_xy: np.ndarray, obstacles: Obstacles
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Ranges (A, M + C) from ``origin_xy`` along each ray to every obstacle (``inf`` on a
    miss), and the obstacles' heights and materials in the same column order."""
    t = np.concatenate(
        [
            cast_rays_segments(origin_xy, dirs_xy, obstacles.segs),
            cast_rays_circles(origin_xy, dirs_xy, obstacles.circles),
        ],
        axis=1,
    )
    height = np.concatenate([obstacles.seg_height_m, obstacles.circle_height_m])
    material = np.concatenate([obstacles.seg_material, obstacles.circle_material])
    return t, height, material


def cast_rays_segments(origin_xy: np.ndarray, dirs_xy: np.ndarray, segs: np.ndarray) -> np.ndarray:
    """Range along each ray to each segment, ``inf`` where a ray misses it.

    origin_xy: (2,) ray origin; dirs_xy: (A, 2) unit directions; segs: (M, 4) x0 y0 x1 y1.
    Returns (A, M) ranges in metres.
    """
    if len(segs) == 0:
        return np.full((len(dirs_xy), 0), NO_HIT)
    p = segs[:, :2] - origin_xy  # (M, 2) segment start relative to the ray origin
    d = segs[:, 2:] - segs[:, :2]  # (M, 2)
    ux = dirs_xy[:, 0:1]
    uy = dirs_xy[:, 1:2]
    denom = ux * d[:, 1] - uy * d[:, 0]  # cross(u, d), (A, M)
    with np.errstate(divide="ignore", invalid="ignore"):
        t = (p[:, 0] * d[:, 1] - p[:, 1] * d[:, 0]) / denom  # along the ray
        s = (p[:, 0] * uy - p[:, 1] * ux) / denom  # along the segment, 0..1 inside
    hit = (np.abs(denom) > 1e-12) & (t > 1e-6) & (s >= 0.0) & (s <= 1.0)
    return np.where(hit, t, NO_HIT)


def cast_rays_circles(
    origin_xy: np.ndarray, dirs_xy: np.ndarray, circles: np.ndarray
) -> np.ndarray:
    """Range along each ray to the near side of each circle (x, y, r); (A, K), ``inf`` = miss."""
    if len(circles) == 0:
        return np.full((len(dirs_xy), 0), NO_HIT)
    c = circles[:, :2] - origin_xy  # (K, 2)
    b = dirs_xy @ c.T  # projection of each centre on each ray, (A, K)
    c2 = np.einsum("ij,ij->i", c, c) - circles[:, 2] ** 2  # (K,)
    disc = b * b - c2
    with np.errstate(invalid="ignore"):
        t = b - np.sqrt(disc)
    # Inside a circle (c2 < 0) the far side is hit; rays never start inside people here.
    hit = (disc >= 0.0) & (t > 1e-6)
    return np.where(hit, t, NO_HIT)


def cast_rays_segments_multi(
    origins_xy: np.ndarray, dirs_xy: np.ndarray, segs: np.ndarray
) -> np.ndarray:
    """Like :func:`cast_rays_segments` but ray a starts at ``origins_xy[a]``; (A, M)."""
    if len(segs) == 0:
        return np.full((len(dirs_xy), 0), NO_HIT)
    p = segs[None, :, :2] - origins_xy[:, None, :]  # (A, M, 2)
    d = segs[:, 2:] - segs[:, :2]
    ux = dirs_xy[:, 0:1]
    uy = dirs_xy[:, 1:2]
    denom = ux * d[:, 1] - uy * d[:, 0]
    with np.errstate(divide="ignore", invalid="ignore"):
        t = (p[..., 0] * d[:, 1] - p[..., 1] * d[:, 0]) / denom
        s = (p[..., 0] * uy - p[..., 1] * ux) / denom
    hit = (np.abs(denom) > 1e-12) & (t > 1e-6) & (s >= 0.0) & (s <= 1.0)
    return np.where(hit, t, NO_HIT)


def cast_rays_circles_multi(
    origins_xy: np.ndarray, dirs_xy: np.ndarray, circles: np.ndarray
) -> np.ndarray:
    """Like :func:`cast_rays_circles` but ray a starts at ``origins_xy[a]``; (A, K)."""
    if len(circles) == 0:
        return np.full((len(dirs_xy), 0), NO_HIT)
    c = circles[None, :, :2] - origins_xy[:, None, :]  # (A, K, 2)
    b = np.einsum("akj,aj->ak", c, dirs_xy)
    c2 = np.einsum("akj,akj->ak", c, c) - circles[None, :, 2] ** 2
    disc = b * b - c2
    with np.errstate(invalid="ignore"):
        t = b - np.sqrt(disc)
    hit = (disc >= 0.0) & (t > 1e-6)
    return np.where(hit, t, NO_HIT)


def point_segment_vectors(points_xy: np.ndarray, segs: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Distance (P, M) and unit vector (P, M, 2) from each segment's nearest point to each point."""
    a = segs[:, :2]
    ab = segs[:, 2:] - a
    ab2 = np.maximum(np.einsum("ij,ij->i", ab, ab), 1e-12)
    ap = points_xy[:, None, :] - a[None, :, :]  # (P, M, 2)
    u = np.clip(np.einsum("pmk,mk->pm", ap, ab) / ab2, 0.0, 1.0)
    diff = ap - u[..., None] * ab[None, :, :]
    dist = np.sqrt(np.einsum("pmk,pmk->pm", diff, diff))
    unit = diff / np.maximum(dist, 1e-9)[..., None]
    return dist, unit


def min_distance_to_segments(points_xy: np.ndarray, segs: np.ndarray) -> np.ndarray:
    """Smallest distance from each point (P, 2) to any segment; ``inf`` without segments."""
    if len(segs) == 0 or len(points_xy) == 0:
        return np.full(len(points_xy), np.inf)
    dist, _ = point_segment_vectors(points_xy, segs)
    return dist.min(axis=1)


def rect_segments(x0: float, y0: float, x1: float, y1: float) -> list[tuple[float, ...]]:
    """The four sides of an axis-aligned rectangle as segments."""
    return [(x0, y0, x1, y0), (x1, y0, x1, y1), (x1, y1, x0, y1), (x0, y1, x0, y0)]


def wall_with_gaps(
    a_xy: np.ndarray, b_xy: np.ndarray, gaps: list[tuple[float, float]]
) -> list[tuple[float, ...]]:
    """Segments of the wall a→b with openings given as (start_m, end_m) along the wall."""
    length = float(np.hypot(*(b_xy - a_xy)))
    u = (b_xy - a_xy) / max(length, 1e-9)
    cuts = [0.0]
    for g0, g1 in sorted(gaps):
        cuts += [max(0.0, g0), min(length, g1)]
    cuts.append(length)
    out = []
    for s0, s1 in zip(cuts[0::2], cuts[1::2], strict=True):
        if s1 - s0 > 0.05:
            p0 = a_xy + u * s0
            p1 = a_xy + u * s1
            out.append((float(p0[0]), float(p0[1]), float(p1[0]), float(p1[1])))
    return out


def resample_polyline(xy: np.ndarray, step_m: float) -> np.ndarray:
    """Points every ``step_m`` along a polyline (first and last kept)."""
    seg = np.hypot(*np.diff(xy, axis=0).T)
    s = np.concatenate([[0.0], np.cumsum(seg)])
    n = max(2, int(np.ceil(s[-1] / step_m)) + 1)
    s_new = np.linspace(0.0, s[-1], n)
    return np.stack([np.interp(s_new, s, xy[:, 0]), np.interp(s_new, s, xy[:, 1])], axis=1)


def moving_average(values: np.ndarray, half_window: int) -> np.ndarray:
    """Centred moving average along axis 0 with edge padding (keeps end points in place)."""
    if half_window <= 0:
        return values.copy()
    pad = [(half_window, half_window)] + [(0, 0)] * (values.ndim - 1)
    padded = np.pad(values, pad, mode="edge")
    kernel = np.ones(2 * half_window + 1) / (2 * half_window + 1)
    if values.ndim == 1:
        return np.convolve(padded, kernel, mode="valid")
    return np.stack(
        [np.convolve(padded[:, k], kernel, mode="valid") for k in range(values.shape[1])], axis=1
    )


def wrap_angle(a: np.ndarray | float) -> np.ndarray | float:
    """Angle wrapped to [-pi, pi)."""
    return (np.asarray(a) + np.pi) % (2.0 * np.pi) - np.pi
