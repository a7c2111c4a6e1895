"""The planner interface: ``plan(scenario) -> PlanResult``.

A planner is a class with a frozen ``Config`` dataclass (its parameters, ROS defaults where a
ROS original exists, units in comments), a ``name`` and a ``plan`` method. Register it in the
``sidewalk.planners`` entry-point group of any installed package.
"""

from __future__ import annotations

import dataclasses
import hashlib
import json
from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any, ClassVar, Protocol, runtime_checkable

import numpy as np

from server.data.scenarios import Scenario


@dataclass(frozen=True)
class PlanResult:
    """A planner's answer for one scenario."""

    path_robot: np.ndarray  # (N, 2) metres, robot frame at t (x forward, y left)
    duration_s: float  # wall time the planner took
    layers: Mapping[str, Any] = field(default_factory=dict)  # optional debug layers (costmaps...)


@runtime_checkable
class Planner(Protocol):
    """What Sidewalk needs from a planner."""

    name: ClassVar[str]
    config: Any  # an instance of the planner's frozen Config dataclass

    def plan(self, scenario: Scenario) -> PlanResult: ...


def config_dict(config: Any) -> dict[str, Any]:
    """A planner config as plain JSON-able data."""
    if dataclasses.is_dataclass(config) and not isinstance(config, type):
        return json.loads(json.dumps(dataclasses.asdict(config), default=_jsonable))
    msg = f"planner config must be a dataclass instance, got {type(config).__name__}"
    raise TypeError(msg)


def config_hash(planner: str, config: Any) -> str:
    """Stable hash of (planner name, parameters): results are keyed on it."""
    blob = json.dumps({"planner": planner, "config": config_dict(config)}, sort_keys=True)
    return hashlib.sha256(blob.encode()).hexdigest()


def _jsonable(value: Any) -> Any:
    if isinstance(value, np.ndarray):
        return value.tolist()
    if isinstance(value, np.generic):
        return value.item()
    return str(value)


MIN_DENSIFY_SPACING_M = 0.005  # m; finer would multiply points without changing the shape


def check_spacing(spacing_m: float) -> None:
    """``spacing_m`` is 0 (raw waypoints) or at least :data:`MIN_DENSIFY_SPACING_M`."""
    if spacing_m != 0 and not spacing_m >= MIN_DENSIFY_SPACING_M:
        msg = f"spacing_m must be 0 or >= {MIN_DENSIFY_SPACING_M} m (got {spacing_m})"
        raise ValueError(msg)


def densify_path(path_robot: np.ndarray, spacing_m: float) -> np.ndarray:
    """The same polyline with points inserted so that consecutive points are at most
    ``spacing_m`` apart (the original vertices kept). Hausdorff compares point sets, so a
    sparse path (e.g. K network waypoints) would otherwise be penalised for its sampling
    rather than its shape. ``spacing_m <= 0`` returns the path unchanged."""
    path = np.asarray(path_robot, dtype=np.float64)
    if spacing_m <= 0 or path.shape[0] < 2:
        return path
    seg = np.diff(path, axis=0)
    n = np.maximum(np.ceil(np.hypot(seg[:, 0], seg[:, 1]) / spacing_m).astype(int), 1)
    f = np.concatenate([np.arange(k) / k for k in n])  # fractions along each segment
    start = np.repeat(np.arange(len(n)), n)
    return np.vstack([path[start] + f[:, None] * seg[start], path[-1:]])
