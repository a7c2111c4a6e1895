"""Learning inputs and targets for one scenario: a robot-centred bird's-eye view and waypoints.

The BEV is a ``(C, NX, NY)`` uint8 tensor in the robot frame at t: index ``[c, i, j]`` covers
``x in [x_min_m + i*res, x_min_m + (i+1)*res)`` and ``y in [y_min_m + j*res, ...)``, so the
first spatial axis points forward (x) and the second to the left (y). Channels:

- ``0 .. n_slices-1``: occupancy (0 or 255) of the points with ``z_min_m < z <= z_max_m``
  from the scans in one time slice of the history, oldest slice first (slice ``n_slices-1``
  ends at t);
- ``n_slices``: the maximum height of those points over the whole history, quantised to
  1..255 over ``(z_min_m, z_max_m]`` (0 = no point).

uint8 keeps a cached dataset small (5 x 128 x 128 = 80 KiB per scenario at the defaults);
models divide by 255.

The state vector is the goal in the robot frame (m) followed by ``odom_history_n`` odometry
samples (x m, y m, v m/s), linearly interpolated at evenly spaced times over the history
(oldest first). The target is the demonstration resampled by arc length to
``n_waypoints + 1`` points with the first point, the robot at (0, 0), dropped.
"""

from __future__ import annotations

import dataclasses
import hashlib
import json
from dataclasses import dataclass

import numpy as np

from server.data.scenarios import Scenario
from server.eval.trajectory_metrics import resample_by_arc_length


@dataclass(frozen=True)
class BEVConfig:
    """What a learning sample holds. The defaults cover a 10 m goal with margin: 128 x 128."""

    resolution_m: float = 0.1  # m per cell
    x_min_m: float = -2.8  # m, behind the robot (the 2 s history mostly lies there)
    x_max_m: float = 10.0  # m, ahead: where 10 m goals lie
    y_min_m: float = -6.4  # m, right
    y_max_m: float = 6.4  # m, left
    n_slices: int = 4  # occupancy channels over the history (4 x 0.5 s at 2 s history)
    history_s: float = 2.0  # s covered by the slices (older scans fall into slice 0)
    z_min_m: float = 0.05  # m above base_link: points at or below are ground, not obstacles
    z_max_m: float = 2.0  # m: points above (ceilings, canopies) do not block a robot
    odom_history_n: int = 4  # odometry samples in the state vector (0 = goal only)
    n_waypoints: int = 16  # K: target/prediction waypoints after the robot's own position

    def __post_init__(self) -> None:
        if not self.resolution_m > 0:
            raise ValueError(f"resolution_m must be > 0 (got {self.resolution_m})")
        if not (self.x_max_m > self.x_min_m and self.y_max_m > self.y_min_m):
            raise ValueError("the BEV window needs x_max_m > x_min_m and y_max_m > y_min_m")
        if self.n_slices < 1 or self.n_waypoints < 1 or self.odom_history_n < 0:
            raise ValueError("n_slices and n_waypoints must be >= 1, odom_history_n >= 0")
        if not self.z_max_m > self.z_min_m:
            raise ValueError("z_max_m must be > z_min_m")
        if not self.history_s > 0:
            raise ValueError(f"history_s must be > 0 (got {self.history_s})")

    @property
    def shape(self) -> tuple[int, int, int]:
        """(channels, NX, NY) of the BEV tensor."""
        nx = round((self.x_max_m - self.x_min_m) / self.resolution_m)
        ny = round((self.y_max_m - self.y_min_m) / self.resolution_m)
        return (self.n_slices + 1, nx, ny)

    @property
    def state_dim(self) -> int:
        """Length of the state vector: goal (2) + 3 per odometry sample."""
        return 2 + 3 * self.odom_history_n

    def to_dict(self) -> dict[str, float | int]:
        return dataclasses.asdict(self)

    def hash(self) -> str:
        """Stable hash of the parameters (cache folders and checkpoints are keyed on it)."""
        blob = json.dumps(self.to_dict(), sort_keys=True)
        return hashlib.sha256(blob.encode()).hexdigest()


def bev_from_points(
    points_robot: np.ndarray, slice_index: np.ndarray, config: BEVConfig
) -> np.ndarray:
    """The BEV tensor of (P, >=3) points x, y, z (robot frame, m) with their slice (P,) ints."""
    c, nx, ny = config.shape
    out = np.zeros((c, nx, ny), dtype=np.uint8)
    if points_robot.shape[0] == 0:
        return out
    x, y, z = points_robot[:, 0], points_robot[:, 1], points_robot[:, 2]
    ix = np.floor((x - config.x_min_m) / config.resolution_m).astype(np.int64)
    iy = np.floor((y - config.y_min_m) / config.resolution_m).astype(np.int64)
    keep = (ix >= 0) & (ix < nx) & (iy >= 0) & (iy < ny) & (z > config.z_min_m)
    keep &= z <= config.z_max_m
    if not keep.any():
        return out
    cell = ix[keep] * ny + iy[keep]
    s = np.clip(slice_index[keep], 0, config.n_slices - 1).astype(np.int64)
    occupied = np.bincount(s * (nx * ny) + cell, minlength=config.n_slices * nx * ny) > 0
    out[: config.n_slices] = occupied.reshape(config.n_slices, nx, ny).astype(np.uint8) * 255
    # Heights quantised to 1..255 so that 0 can mean "nothing seen here".
    frac = (z[keep] - config.z_min_m) / (config.z_max_m - config.z_min_m)
    q = np.clip(np.ceil(frac * 255.0), 1, 255).astype(np.uint8)
    height = np.zeros(nx * ny, dtype=np.uint8)
    np.maximum.at(height, cell, q)
    out[config.n_slices] = height.reshape(nx, ny)
    return out


def scan_slices(scan_dt_s: np.ndarray, config: BEVConfig) -> np.ndarray:
    """Slice index (S,) of each scan from its time before t (s, <= 0); oldest slice is 0."""
    width_s = config.history_s / config.n_slices
    k = np.floor((np.asarray(scan_dt_s, dtype=np.float64) + config.history_s) / width_s)
    # A scan exactly at t belongs to the newest slice, not one past it.
    return np.clip(k, 0, config.n_slices - 1).astype(np.int64)


def scenario_bev(scenario: Scenario, config: BEVConfig) -> np.ndarray:
    """The (C, NX, NY) uint8 BEV of a scenario's LiDAR history (zeros without LiDAR)."""
    scans = scenario.scans_robot
    if not scans:
        return np.zeros(config.shape, dtype=np.uint8)
    slices = scan_slices(scenario.scan_dt_s, config)
    points = np.concatenate(scans, axis=0)
    per_point = np.repeat(slices, [s.shape[0] for s in scans])
    return bev_from_points(points, per_point, config)


def scenario_state(scenario: Scenario, config: BEVConfig) -> np.ndarray:
    """The (state_dim,) float32 state: goal x, y (m), then odometry samples x, y, v."""
    parts = [np.asarray(scenario.goal_robot, dtype=np.float64)[:2]]
    n = config.odom_history_n
    if n:
        hist = np.asarray(scenario.odom_history_robot, dtype=np.float64)
        if hist.shape[0] == 0:
            parts.append(np.zeros(3 * n))
        else:
            t_query = np.linspace(-config.history_s, 0.0, n)
            # np.interp holds the end values outside the recorded window (short histories).
            cols = [np.interp(t_query, hist[:, 0], hist[:, c]) for c in (1, 2, 4)]
            parts.append(np.stack(cols, axis=1).reshape(-1))
    return np.concatenate(parts).astype(np.float32)


def demo_waypoints(demo_robot: np.ndarray, n_waypoints: int) -> np.ndarray:
    """The (K, 2) float32 target: the demonstration at K + 1 arc-length points, minus (0, 0)."""
    return resample_by_arc_length(demo_robot, n_waypoints + 1)[1:].astype(np.float32)


def straight_line_waypoints(goal_robot: np.ndarray, n_waypoints: int) -> np.ndarray:
    """(K, 2) points evenly spaced on the segment from the robot to the goal (goal last)."""
    frac = np.arange(1, n_waypoints + 1, dtype=np.float64) / n_waypoints
    return (frac[:, None] * np.asarray(goal_robot, dtype=np.float64)[None, :2]).astype(np.float32)
