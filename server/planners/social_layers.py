"""social_navigation_layers' ProxemicLayer (planners.md §2) as one vectorised grid function.

Per person an asymmetric Gaussian: isotropic behind (variance ``covariance``), stretched in
front along the walking direction (variance ``covariance * (1 + |v| * factor)``). Values below
``cutoff`` are not written; the rest are truncated to uint8 exactly as ``(unsigned char) a``.
The layer is soft (peak 77 < 253) and is max-combined into the master grid after inflation, so
it is never inflated (``costmap.build_costmap(..., extra_layers=[layer])``).

Faithful to ``DLu/navigation_layers : social_navigation_layers/src/proxemic_layer.cpp``
including its quirks: the box is ``int((base + point) / res)`` cells on both sides (square even
for a walking person), its corner is found with ``worldToMapNoBounds`` (C++ ``int`` truncation
towards zero), and each cell is evaluated at ``ox + res/2 + i*res`` (offsets from the box
corner, not the cell's own centre). Difference: the layer is returned on its own grid (0 where
nothing is written) instead of writing into the master grid, so the master's "skip cells that
are 255" rule is applied by the max-combine in ``build_costmap``, which never lowers a cell.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from server.perception.people import Person


@dataclass(frozen=True)
class ProxemicConfig:
    """ProxemicLayer.cfg defaults (planners.md §2)."""

    amplitude: float = 77.0  # peak cost (0-254)
    covariance: float = 0.25  # m^2, used as a variance (sigma 0.5 m)
    cutoff: float = 10.0  # smallest cost written
    factor: float = 5.0  # front variance scale per m/s of speed

    def __post_init__(self) -> None:
        if not (0 < self.cutoff and self.amplitude > 0 and self.covariance > 0):
            msg = "amplitude, covariance and cutoff must be > 0"
            raise ValueError(msg)
        if self.factor < 0:
            raise ValueError(f"factor must be >= 0 (got {self.factor})")


def gaussian(
    x: np.ndarray,
    y: np.ndarray,
    x0: float,
    y0: float,
    amplitude: float,
    varx: float,
    vary: float,
    skew: float,
) -> np.ndarray:
    """proxemic_layer.cpp ``gaussian``: the Gaussian in the frame rotated by ``skew``."""
    dx, dy = x - x0, y - y0
    h = np.hypot(dx, dy)
    a = np.arctan2(dy, dx)
    mx = np.cos(a - skew) * h
    my = np.sin(a - skew) * h
    return amplitude * np.exp(-(mx**2 / (2 * varx) + my**2 / (2 * vary)))


def get_radius(cutoff: float, amplitude: float, variance: float) -> float:
    """Distance (m) at which the Gaussian falls to ``cutoff``."""
    return math.sqrt(-2 * variance * math.log(cutoff / amplitude))


def shortest_angular_distance(a: float, b: np.ndarray) -> np.ndarray:
    """angles::shortest_angular_distance(from=a, to=b), in [-pi, pi]."""
    d = np.mod(b - a + math.pi, 2 * math.pi) - math.pi
    return np.where(d < -math.pi, d + 2 * math.pi, d)


def proxemic_layer(
    people: Sequence[Person],
    origin_xy_robot: tuple[float, float],
    shape: tuple[int, int],
    resolution_m: float,
    config: ProxemicConfig | None = None,
) -> np.ndarray:
    """(H, W) uint8 ProxemicLayer costs on the grid (origin = lower-left corner of cell 0, 0)."""
    cfg = config or ProxemicConfig()
    h_cells, w_cells = shape
    layer = np.zeros(shape, dtype=np.uint8)
    if cfg.cutoff >= cfg.amplitude:  # updateCosts returns early
        return layer
    res = resolution_m
    base = get_radius(cfg.cutoff, cfg.amplitude, cfg.covariance)
    for p in people:
        angle = math.atan2(p.vy_mps, p.vx_mps)
        factor = 1.0 + math.hypot(p.vx_mps, p.vy_mps) * cfg.factor
        point = get_radius(cfg.cutoff, cfg.amplitude, cfg.covariance * factor)
        size = max(1, int((base + point) / res))
        cx, cy = p.x_m, p.y_m
        oy = cy - base if math.sin(angle) > 0 else cy + (point - base) * math.sin(angle) - base
        ox = cx - base if math.cos(angle) >= 0 else cx + (point - base) * math.cos(angle) - base
        dx = int((ox - origin_xy_robot[0]) / res)  # worldToMapNoBounds: C++ int truncation
        dy = int((oy - origin_xy_robot[1]) / res)
        i0, i1 = max(0, -dx), min(size, w_cells - dx)
        j0, j1 = max(0, -dy), min(size, h_cells - dy)
        if i0 >= i1 or j0 >= j1:
            continue
        i = np.arange(i0, i1)
        j = np.arange(j0, j1)
        x = (ox + res / 2 + i * res)[None, :]
        y = (oy + res / 2 + j * res)[:, None]
        diff = shortest_angular_distance(angle, np.arctan2(y - cy, x - cx))
        front = gaussian(
            x, y, cx, cy, cfg.amplitude, cfg.covariance * factor, cfg.covariance, angle
        )
        rear = gaussian(x, y, cx, cy, cfg.amplitude, cfg.covariance, cfg.covariance, 0.0)
        a = np.where(np.abs(diff) < math.pi / 2, front, rear)
        value = np.where(a >= cfg.cutoff, np.floor(a), 0).astype(np.uint8)
        block = layer[j0 + dy : j1 + dy, i0 + dx : i1 + dx]
        np.maximum(block, value, out=block)
    return layer
