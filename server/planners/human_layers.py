"""CoHAN's costmap human layers: StaticHumanLayer ("safety") and HumanVisibilityLayer.

Re-implements ``sphanit/CoHAN_Planner : human_layers/src/{human_layer, static_human_layer,
human_visibility_layer}.cpp`` (planners.md §4.2). Both layers write, for every marked human,

    val = A / max(d, 1) * exp(-d^2 / (2 var)),   var = radius  (metres used as a variance)

into the cells of a ``2 radius`` box around the human, keeping a cell only where
``sqrt(-2 var ln(val / A)) <= radius`` (marked out to d ~ 1.254 m for radius 1.5), as
``max((uchar) val, old)``; cells that are NO_INFORMATION (255) are left alone. The visibility
layer marks only cells behind the human (``dot(heading, p - h) <= 0``). They run after the
inflation layer, so their costs are never inflated (§4.1).

The box is sampled exactly like the C++: ``width = max(1, int(2 radius / res))`` cells from
``worldToMapNoBounds(h - radius)``, each sampled at ``h - radius + res/2 + i res`` (the box
origin, not the cell centre).
"""

from __future__ import annotations

import dataclasses
from collections.abc import Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

if TYPE_CHECKING:
    from server.planners.costmap import Costmap

NO_INFORMATION = 255


@dataclass(frozen=True)
class HumanLayerConfig:
    """One human layer (HumanLayer.cfg / HumanVLayer.cfg of sphanit/CoHAN_Planner)."""

    amplitude: float  # cost at the human (uchar-cast)
    radius_m: float = 1.5  # m: box half-width, cut-off radius, and (as m^2) the variance
    behind_only: bool = False  # visibility layer: mark only dot(heading, p - h) <= 0

    def __post_init__(self) -> None:
        if not self.radius_m > 0:
            msg = f"radius_m must be > 0 (got {self.radius_m})"
            raise ValueError(msg)
        if not 0 < self.amplitude < 256:
            msg = f"amplitude must be in (0, 256) (got {self.amplitude})"
            raise ValueError(msg)


STATIC_HUMAN_LAYER = HumanLayerConfig(amplitude=150.0, radius_m=1.5)  # HumanLayer.cfg
HUMAN_VISIBILITY_LAYER = HumanLayerConfig(amplitude=254.0, radius_m=1.5, behind_only=True)


def human_layer_value(distance_m: np.ndarray, amplitude: float, radius_m: float) -> np.ndarray:
    """The layer's float value at ``distance_m`` (NaN beyond the cut-off), before the uchar cast."""
    d = np.asarray(distance_m, dtype=np.float64)
    var = radius_m
    val = amplitude / np.maximum(d, 1.0) * np.exp(-(d * d) / (2.0 * var))
    with np.errstate(invalid="ignore", divide="ignore"):
        rad = np.sqrt(-2.0 * var * np.log(val / amplitude))
    # rad is NaN only for val > A, impossible here; the C++ `rad > radius` test skips the cell.
    return np.where(rad > radius_m, np.nan, val)


def human_layer_cost(
    shape: tuple[int, int],
    resolution_m: float,
    origin_xy_robot: tuple[float, float],
    xy_robot: np.ndarray,
    yaw_rad: np.ndarray,
    layer: HumanLayerConfig,
) -> np.ndarray:
    """(H, W) uint8 costs of one layer for humans at ``xy_robot`` (n, 2) heading ``yaw_rad`` (n,).

    0 where the layer writes nothing; combine with ``np.maximum`` (see ``apply_human_layers``).
    """
    out = np.zeros(shape, dtype=np.uint8)
    xy = np.asarray(xy_robot, dtype=np.float64).reshape(-1, 2)
    yaw = np.asarray(yaw_rad, dtype=np.float64).reshape(-1)
    res, r = float(resolution_m), float(layer.radius_m)
    n_box = max(1, int(2.0 * r / res))
    steps = np.arange(n_box)
    for (cx, cy), theta in zip(xy, yaw, strict=True):  # a handful of humans, each box vectorised
        ox, oy = cx - r, cy - r
        # worldToMapNoBounds: C cast truncates toward zero.
        mx = int(np.trunc((ox - origin_xy_robot[0]) / res))
        my = int(np.trunc((oy - origin_xy_robot[1]) / res))
        i = steps[(steps + mx >= 0) & (steps + mx < shape[1])]
        j = steps[(steps + my >= 0) & (steps + my < shape[0])]
        if i.size == 0 or j.size == 0:
            continue
        px = ox + res / 2.0 + i * res  # (ni,)
        py = oy + res / 2.0 + j * res  # (nj,)
        dx, dy = px[None, :] - cx, py[:, None] - cy  # rows = y, columns = x
        val = human_layer_value(np.hypot(dx, dy), layer.amplitude, r)
        keep = ~np.isnan(val)
        if layer.behind_only:
            keep &= np.cos(theta) * dx + np.sin(theta) * dy <= 0.0
        cvalue = np.where(keep, np.nan_to_num(val), 0.0).astype(np.uint8)  # (uchar) truncates
        block = out[my + j[0] : my + j[-1] + 1, mx + i[0] : mx + i[-1] + 1]
        np.maximum(block, cvalue, out=block)
    return out


def apply_human_layers(
    costmap: Costmap,
    xy_robot: np.ndarray,
    yaw_rad: np.ndarray,
    layers: Sequence[HumanLayerConfig] = (STATIC_HUMAN_LAYER, HUMAN_VISIBILITY_LAYER),
) -> tuple[Costmap, np.ndarray]:
    """The costmap with the human layers max-combined into it, and the combined layer (H, W).

    ``costmap`` is the master after inflation; unknown (255) master cells are skipped, as the
    layers' ``old_cost == NO_INFORMATION`` test does.
    """
    shape = costmap.cost.shape
    combined = np.zeros(shape, dtype=np.uint8)
    for layer in layers:
        np.maximum(
            combined,
            human_layer_cost(
                shape, costmap.resolution_m, costmap.origin_xy_robot, xy_robot, yaw_rad, layer
            ),
            out=combined,
        )
    master = costmap.cost
    cost = np.where(master == NO_INFORMATION, master, np.maximum(master, combined))
    return dataclasses.replace(costmap, cost=cost.astype(np.uint8)), combined


def static_human_mask(vxy_mps: np.ndarray, static_speed_mps: float) -> np.ndarray:
    """(n,) True for humans the layers mark: |vx| + |vy| below ``static_speed_mps``.

    HumanLayer::updateBounds marks a human only with twist |vx| + |vy| + |w| < 1e-4 and HATEB
    state STATIC; moving humans are left to HATEB's elastic bands.
    """
    v = np.asarray(vxy_mps, dtype=np.float64).reshape(-1, 2)
    return np.abs(v).sum(axis=1) < static_speed_mps
