"""costmap_2d rebuilt offline from one scenario: obstacle layer + inflation layer.

The grid is a robot-frame window (x forward, y left) holding the start (0, 0) and the goal with
``margin_m`` around both; row index = y, column = x, cell [0, 0] has its lower-left corner at
``origin_xy_robot`` (planners.md §1.2: ``worldToMap`` / ``mapToWorld``).

Obstacle layer (§1.4, ``obstacle_layer.cpp``): the scenario's scans are replayed oldest first
into one persistent grid. Per scan: the points inside the height band are ray traced from the
sensor origin (Bresenham, ``raytrace_range_m``, endpoint clipped to the window, final cell
cleared as in noetic ``bresenham2D``) and cleared, then those closer than ``obstacle_range_m``
(3-D distance) are marked 254. A later scan therefore clears an earlier mark only where its
rays pass. The sensor origin of a scan is the robot's base_link position at that scan's time
(``odom_history_robot`` interpolated at ``scan_dt_s``), z = 0: the LiDAR's mounting offset
(0.22 m forward, 0.38 m up on the Jackal) is not applied — a documented simplification.
Finally the footprint at t is cleared (``footprint_clearing_enabled``).

Inflation layer (§1.5, ``inflation_layer.cpp``): an exact Euclidean distance transform to the
nearest 254 cell replaces the wavefront (its cached ``hypot`` tables give the same distances),
then the truncating formula, 253 inside the inscribed radius and nothing written beyond
``cellDistance(inflation_radius)``.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from numba import njit
from scipy import ndimage

from server.data.scenarios import Scenario

FREE_SPACE = 0
INSCRIBED_INFLATED_OBSTACLE = 253
LETHAL_OBSTACLE = 254
NO_INFORMATION = 255
MIN_RESOLUTION_M = 0.01  # m/cell; finer is refused (see CostmapConfig.__post_init__)

# Footprints in base_link (planners.md §5).
JACKAL_POLYGON_M = ((-0.21, -0.165), (-0.21, 0.165), (0.21, 0.165), (0.21, -0.165))
SPOT_POLYGON_M = ((-0.55, -0.25), (-0.55, 0.25), (0.55, 0.25), (0.55, -0.25))
JACKAL_PADDING_M = 0.1  # jackal_navigation costmap_common_params.yaml footprint_padding
SPOT_PADDING_M = 0.01  # no public Spot costmap config (UNCONFIRMED): costmap_2d default padding


def _point_segment_distance(p: np.ndarray, a: np.ndarray, b: np.ndarray) -> float:
    ab = b - a
    t = 0.0 if not ab.any() else float(np.clip(np.dot(p - a, ab) / np.dot(ab, ab), 0.0, 1.0))
    return float(np.linalg.norm(p - (a + t * ab)))


@dataclass(frozen=True)
class Footprint:
    """Robot polygon in base_link (m) and its costmap_2d padding (``padFootprint``)."""

    polygon_m: tuple[tuple[float, float], ...]
    padding_m: float

    @property
    def padded_m(self) -> np.ndarray:
        """(V, 2) vertices after ``padFootprint``: each coordinate moved outwards by padding."""
        p = np.asarray(self.polygon_m, dtype=np.float64)
        return p + np.sign(p) * self.padding_m

    @property
    def inscribed_radius_m(self) -> float:
        """Min distance from (0, 0) to the padded polygon's vertices and edges."""
        return min(self._distances())

    @property
    def circumscribed_radius_m(self) -> float:
        """Max distance from (0, 0) to the padded polygon's vertices and edges."""
        return max(self._distances())

    def _distances(self) -> list[float]:
        v = self.padded_m
        o = np.zeros(2)
        d = [float(np.linalg.norm(p)) for p in v]
        d += [_point_segment_distance(o, v[i], v[(i + 1) % len(v)]) for i in range(len(v))]
        return d


def footprint_for(robot: str, padding_m: float | None = None) -> Footprint:
    """The Jackal (jackal_navigation, padding 0.1) or Spot (1.1 x 0.5 m) footprint, §5."""
    if robot == "jackal":
        return Footprint(JACKAL_POLYGON_M, JACKAL_PADDING_M if padding_m is None else padding_m)
    if robot == "spot":
        return Footprint(SPOT_POLYGON_M, SPOT_PADDING_M if padding_m is None else padding_m)
    msg = f"no footprint for robot {robot!r} (expected 'jackal' or 'spot')"
    raise ValueError(msg)


@dataclass(frozen=True)
class CostmapConfig:
    """costmap_2d parameters. Defaults mirror the SCAND Jackal move_base (jackal_navigation).

    The public SCAND pipeline replays bags into a live move_base whose costmap config is not
    published (scand.md §4.1); the Jackal's own jackal_navigation params (planners.md §5) are the
    nearest source: obstacle_range 2.5 / raytrace_range 3.0, marking + clearing. Consequence,
    kept on purpose: beyond 2.5 m from where the robot was during the 2 s window nothing is
    marked, so most of a 10 m goal window is free, exactly as the live costmap at t was (it
    only ever marked hits < 2.5 m). Override the ranges to see further.
    """

    resolution_m: float = 0.05  # m/cell, Costmap2D.cfg and jackal local/global costmaps
    margin_m: float = 3.0  # m around start and goal (>= raytrace_range: robot rays stay inside)
    obstacle_range_m: float = 2.5  # m, 3-D, marking (ObstaclePlugin / jackal_navigation)
    raytrace_range_m: float = 3.0  # m, clearing (ObstaclePlugin / jackal_navigation)
    # Height band in base_link (z ~ ground). jackal_navigation's -2.0..2.0 applies to a 2-D
    # LaserScan; on the raw VLP-16 cloud it would mark the ground, so the §5 offline recipe's
    # lower bound (~0.05-0.25 m above ground) is used with ObstaclePlugin's max 2.0 m.
    min_obstacle_height_m: float = 0.1  # m
    max_obstacle_height_m: float = 2.0  # m, ObstaclePlugin max_obstacle_height
    clearing: bool = True  # jackal_navigation sets clearing: true (ROS per-source default false)
    track_unknown_space: bool = False  # LayeredCostmap default: unseen cells are FREE (0)
    footprint_clearing: bool = True  # footprint_clearing_enabled (ObstaclePlugin default)
    inflation_radius_jackal_m: float = 0.30  # jackal_navigation inflater_layer
    inflation_radius_spot_m: float = 0.55  # InflationPlugin default (no Spot config; UNCONFIRMED)
    cost_scaling_factor: float = 10.0  # InflationPlugin default (jackal_navigation leaves it)

    def __post_init__(self) -> None:
        for name in ("resolution_m", "obstacle_range_m", "raytrace_range_m"):
            if not getattr(self, name) > 0:
                msg = f"{name} must be > 0 (got {getattr(self, name)})"
                raise ValueError(msg)
        # A finer grid makes the planners' cost grow with the square of 1/resolution; below
        # 1 cm a request would run for hours instead of failing.
        if self.resolution_m < MIN_RESOLUTION_M:
            msg = f"resolution_m must be >= {MIN_RESOLUTION_M} m (got {self.resolution_m})"
            raise ValueError(msg)
        if self.margin_m < 0 or self.min_obstacle_height_m > self.max_obstacle_height_m:
            msg = "margin_m must be >= 0 and min_obstacle_height_m <= max_obstacle_height_m"
            raise ValueError(msg)

    def inflation_radius_for(self, robot: str) -> float:
        """inflation_radius (m) for the robot."""
        return self.inflation_radius_spot_m if robot == "spot" else self.inflation_radius_jackal_m

    def costmap_config(self) -> CostmapConfig:
        """Just the costmap fields (subclasses such as MoveBaseConfig carry more)."""
        names = CostmapConfig.__dataclass_fields__
        return CostmapConfig(**{k: getattr(self, k) for k in names})


@dataclass(frozen=True)
class Costmap:
    """A costmap_2d master grid in the robot frame at t."""

    cost: np.ndarray  # (H, W) uint8 0..255 (254 lethal, 253 inscribed, 255 unknown); [row=y, col=x]
    resolution_m: float
    origin_xy_robot: tuple[float, float]  # lower-left CORNER of cell [0, 0]

    @property
    def shape(self) -> tuple[int, int]:
        return self.cost.shape

    def world_to_cell(self, xy_robot: np.ndarray) -> np.ndarray:
        """(N, 2) robot-frame points -> (N, 2) int (col, row), ``worldToMap`` (floor).

        A 1e-9-cell nudge keeps points on a cell corner (the robot at (0, 0) on a grid-aligned
        window) in the cell above/right despite float error, as exact arithmetic would.
        """
        xy = np.atleast_2d(np.asarray(xy_robot, dtype=np.float64))
        o = np.asarray(self.origin_xy_robot)
        return np.floor((xy - o) / self.resolution_m + 1e-9).astype(np.int64)

    def cell_to_world(self, cells: np.ndarray) -> np.ndarray:
        """(N, 2) (col, row) -> (N, 2) robot-frame cell centres, ``mapToWorld`` (+0.5)."""
        c = np.atleast_2d(np.asarray(cells, dtype=np.float64))
        return np.asarray(self.origin_xy_robot) + (c + 0.5) * self.resolution_m

    def contains(self, cells: np.ndarray) -> np.ndarray:
        """(N,) bool: (col, row) inside the grid."""
        c = np.atleast_2d(np.asarray(cells))
        h, w = self.cost.shape
        return (c[:, 0] >= 0) & (c[:, 0] < w) & (c[:, 1] >= 0) & (c[:, 1] < h)


def costmap_window(
    goal_robot: np.ndarray, config: CostmapConfig
) -> tuple[tuple[float, float], tuple[int, int]]:
    """(origin_xy_robot, (H, W)) of a grid-aligned window holding (0, 0) and the goal + margin.

    The origin is a whole number of cells from (0, 0), so the robot sits on a cell corner and
    navfn's ``ox + x·res`` path conversion puts the first path point exactly at (0, 0).
    """
    res = config.resolution_m
    g = np.asarray(goal_robot, dtype=np.float64)
    lo = np.minimum(g, 0.0) - config.margin_m
    hi = np.maximum(g, 0.0) + config.margin_m
    lo_cells = np.floor(lo / res).astype(np.int64)
    hi_cells = np.ceil(hi / res).astype(np.int64)
    shape = (int(hi_cells[1] - lo_cells[1]), int(hi_cells[0] - lo_cells[0]))
    return (float(lo_cells[0] * res), float(lo_cells[1] * res)), shape


def sensor_origins(scenario: Scenario) -> np.ndarray:
    """(S, 2) robot-frame base_link position at each scan time (odometry interpolated)."""
    hist = np.asarray(scenario.odom_history_robot, dtype=np.float64)
    dt = np.asarray(scenario.scan_dt_s, dtype=np.float64)
    if hist.shape[0] == 0:
        return np.zeros((dt.shape[0], 2))
    return np.column_stack(
        [np.interp(dt, hist[:, 0], hist[:, 1]), np.interp(dt, hist[:, 0], hist[:, 2])]
    )


@njit(cache=True)
def _update_scan(grid, cx, cy, ex, ey, mark, ox_cell, oy_cell, max_len, clearing):
    """Clear Bresenham rays origin -> endpoint cell (costmap_2d raytraceLine), then mark."""
    h, w = grid.shape
    if clearing and 0 <= ox_cell < w and 0 <= oy_cell < h:
        for k in range(cx.shape[0]):
            dx = cx[k] - ox_cell
            dy = cy[k] - oy_cell
            abs_dx = abs(dx)
            abs_dy = abs(dy)
            sx = 1 if dx >= 0 else -1
            sy = 1 if dy >= 0 else -1
            x = ox_cell
            y = oy_cell
            # bresenham2D along the major axis; the final cell is cleared too (noetic).
            if abs_dx >= abs_dy:
                err = abs_dx // 2
                n = min(max_len, abs_dx)
                for _ in range(n):
                    grid[y, x] = 0
                    x += sx
                    err += abs_dy
                    if err >= abs_dx:
                        y += sy
                        err -= abs_dx
            else:
                err = abs_dy // 2
                n = min(max_len, abs_dy)
                for _ in range(n):
                    grid[y, x] = 0
                    y += sy
                    err += abs_dx
                    if err >= abs_dy:
                        x += sx
                        err -= abs_dy
            grid[y, x] = 0
    for k in range(ex.shape[0]):
        if mark[k]:
            grid[ey[k], ex[k]] = 254


def obstacle_layer(
    scenario: Scenario,
    config: CostmapConfig,
    origin_xy_robot: tuple[float, float],
    shape: tuple[int, int],
) -> np.ndarray:
    """(H, W) uint8 0/254 (255 = never seen with ``track_unknown_space``) from the scans."""
    res = config.resolution_m
    o = np.asarray(origin_xy_robot, dtype=np.float64)
    h, w = shape
    # Untracked unknown is FREE; tracked unknown cells start at 255 and only rays clear them.
    grid = np.full(shape, 255 if config.track_unknown_space else 0, dtype=np.uint8)
    origins = sensor_origins(scenario)
    order = np.argsort(np.asarray(scenario.scan_dt_s), kind="stable")
    max_len = int(math.ceil(config.raytrace_range_m / res))  # cellDistance(raytrace_range)
    lo, hi = o, o + np.array([w, h]) * res
    for i in order:
        pts = np.asarray(scenario.scans_robot[i], dtype=np.float64)
        z = pts[:, 2]
        keep = (z >= config.min_obstacle_height_m) & (z <= config.max_obstacle_height_m)
        keep &= np.isfinite(pts[:, :3]).all(axis=1)
        p = pts[keep]
        s = origins[i]
        if not p.shape[0]:
            continue
        d = p[:, :2] - s
        rng3 = np.sqrt((d**2).sum(axis=1) + p[:, 2] ** 2)
        # Ray endpoints: capped at raytrace_range, then clipped to the window along the ray.
        dist2 = np.linalg.norm(d, axis=1)
        scale = np.minimum(1.0, config.raytrace_range_m / np.maximum(dist2, 1e-12))
        end = s + d * scale[:, None]
        t = np.ones(end.shape[0])
        for ax in range(2):
            dd = end[:, ax] - s[ax]
            with np.errstate(divide="ignore", invalid="ignore"):
                t_lo = np.where(end[:, ax] < lo[ax], (lo[ax] - s[ax]) / dd, 1.0)
                t_hi = np.where(end[:, ax] > hi[ax], (hi[ax] - 1e-9 - s[ax]) / dd, 1.0)
            t = np.minimum(t, np.minimum(t_lo, t_hi))
        end = s + (end - s) * np.clip(t, 0.0, 1.0)[:, None]
        ce = np.floor((end - o) / res + 1e-9).astype(np.int64)
        ce[:, 0] = np.clip(ce[:, 0], 0, w - 1)
        ce[:, 1] = np.clip(ce[:, 1], 0, h - 1)
        cm = np.floor((p[:, :2] - o) / res + 1e-9).astype(np.int64)
        inside = (cm[:, 0] >= 0) & (cm[:, 0] < w) & (cm[:, 1] >= 0) & (cm[:, 1] < h)
        mark = inside & (rng3 < config.obstacle_range_m)
        cm[~inside] = 0
        sc = np.floor((s - o) / res + 1e-9).astype(np.int64)
        _update_scan(
            grid,
            ce[:, 0].copy(),
            ce[:, 1].copy(),
            cm[:, 0].copy(),
            cm[:, 1].copy(),
            mark,
            int(sc[0]),
            int(sc[1]),
            max_len,
            config.clearing,
        )
    return grid


def _footprint_cells(fp: Footprint, origin_xy_robot, shape, res: float) -> np.ndarray:
    """(H, W) bool: cell centres inside the padded footprint at the robot pose at t."""
    h, w = shape
    xs = origin_xy_robot[0] + (np.arange(w) + 0.5) * res
    ys = origin_xy_robot[1] + (np.arange(h) + 0.5) * res
    v = fp.padded_m
    inside = np.zeros(shape, dtype=bool)
    lo, hi = v.min(axis=0), v.max(axis=0)  # the §5 footprints are axis-aligned rectangles
    cx = (xs >= lo[0]) & (xs <= hi[0])
    cy = (ys >= lo[1]) & (ys <= hi[1])
    inside[np.ix_(cy, cx)] = True
    return inside


def inflation_cost(
    distance_m: np.ndarray | float, inscribed_radius_m: float, cost_scaling_factor: float
) -> np.ndarray:
    """``InflationLayer::computeCost`` on distances in metres (uint8, C truncation)."""
    d = np.asarray(distance_m, dtype=np.float64)
    factor = np.exp(-1.0 * cost_scaling_factor * (d - inscribed_radius_m))
    cost = np.floor(252.0 * factor).astype(np.int64)  # (unsigned char) of a positive double
    cost = np.where(d <= inscribed_radius_m, INSCRIBED_INFLATED_OBSTACLE, cost)
    cost = np.where(d == 0.0, LETHAL_OBSTACLE, cost)
    return np.clip(cost, 0, 254).astype(np.uint8)


def distance_to_zero_cells(mask: np.ndarray) -> np.ndarray:
    """Euclidean distance, in cells, from each nonzero cell of ``mask`` to the nearest zero cell."""
    dist = ndimage.distance_transform_edt(mask)
    # scipy is untyped here; the result is an array whenever only distances are asked for.
    assert isinstance(dist, np.ndarray)
    return dist


def inflate(
    cost_u8: np.ndarray,
    resolution_m: float,
    inscribed_radius_m: float,
    inflation_radius_m: float,
    cost_scaling_factor: float,
) -> np.ndarray:
    """The inflation layer on a master grid: seeds = cells equal to 254 only.

    Cells within ``cellDistance(inflation_radius)`` cells of a seed get
    ``max(old, inflation_cost(d))``; an unknown (255) cell is overwritten only by >= 253.
    """
    master = np.asarray(cost_u8, dtype=np.uint8)
    lethal = master == LETHAL_OBSTACLE
    if not lethal.any():
        return master.copy()
    d_cells = distance_to_zero_cells(~lethal)
    reach = d_cells <= math.ceil(inflation_radius_m / resolution_m)  # cellDistance
    c = inflation_cost(d_cells * resolution_m, inscribed_radius_m, cost_scaling_factor)
    c = np.where(reach, c, 0).astype(np.uint8)
    unknown = master == NO_INFORMATION
    out = np.maximum(master, c)
    out = np.where(unknown & (c >= INSCRIBED_INFLATED_OBSTACLE), c, out)
    return out.astype(np.uint8)


def build_costmap(
    scenario: Scenario,
    config: CostmapConfig,
    footprint: Footprint,
    *,
    extra_layers: Sequence[np.ndarray] = (),
) -> Costmap:
    """Obstacle layer -> inflation -> max-combine ``extra_layers`` (soft, never inflated).

    ``extra_layers`` are (H, W) uint8 grids on the window ``costmap_window(goal, config)``
    (e.g. social layers); 255 in an extra layer is skipped (``updateWithMax``).
    """
    origin, shape = costmap_window(scenario.goal_robot, config)
    grid = obstacle_layer(scenario, config, origin, shape)
    if config.footprint_clearing:
        grid[_footprint_cells(footprint, origin, shape, config.resolution_m)] = FREE_SPACE
    cost = inflate(
        grid,
        config.resolution_m,
        footprint.inscribed_radius_m,
        config.inflation_radius_for(scenario.robot),
        config.cost_scaling_factor,
    )
    for layer in extra_layers:
        arr = np.asarray(layer, dtype=np.uint8)
        if arr.shape != cost.shape:
            msg = f"extra layer shape {arr.shape} != costmap shape {cost.shape}"
            raise ValueError(msg)
        take = (arr != NO_INFORMATION) & ((cost == NO_INFORMATION) | (arr > cost))
        cost = np.where(take, arr, cost)
    return Costmap(cost=cost, resolution_m=config.resolution_m, origin_xy_robot=origin)
