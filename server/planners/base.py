"""The planner interface: ``plan(scenario) -> PlanResult``.

A planner is a class with a frozen ``Config`` dataclass (its parameters, ROS defaults where a
ROS original exists, units in comments), a ``name`` and a ``plan`` method. Register it in the
``sidewalk.planners`` entry-point group of any installed package.

Every planner answers with one :class:`PlanResult` whose ``status`` is exactly one of

- ``"ok"``: ``path_robot`` reaches the goal (``reason`` is empty);
- ``"partial"``: a path that stops short of the goal (e.g. a search budget ran out); it is
  scored as planned and flagged;
- ``"failed"``: no path at all; ``path_robot`` is (0, 2) and ``reason`` says why. It scores
  Hausdorff = inf: never compliant, always a deviation (``server.eval.evaluate.score_plan``).

Debug output travels in the typed :class:`PlanLayers`, never in a free-form mapping, so every
consumer (bird's-eye view, playback, API) reads the same types from every planner.
"""

from __future__ import annotations

import dataclasses
import hashlib
import json
import math
from collections.abc import Iterable, Mapping
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any, ClassVar, Literal, Protocol, runtime_checkable

import numpy as np

from server.data.scenarios import Scenario

if TYPE_CHECKING:  # runtime imports would pull numba/scipy into every registry lookup
    from server.perception.people import Person
    from server.planners.costmap import Costmap

PlanStatus = Literal["ok", "partial", "failed"]
PLAN_STATUSES: tuple[PlanStatus, ...] = ("ok", "partial", "failed")


@dataclass(frozen=True)
class HybridVote:
    """A gated planner's choice on one scenario: what playback switches on."""

    vote: str  # planner whose path was chosen, e.g. "move_base" | "bc"
    paths: Mapping[str, np.ndarray]  # every candidate's (N, 2) path (m, robot frame at t)
    p_compliant: float | None = None  # the gate's P(geometric plan compliant), in [0, 1]


@dataclass(frozen=True)
class PlanLayers:
    """Optional debug layers of a plan; None where the planner does not produce one.

    Grids share the costmap window (``costmap.origin_xy_robot``, ``costmap.resolution_m``).
    """

    costmap: Costmap | None = None  # the master grid the plan was made on
    potential: np.ndarray | None = None  # (H, W) float32 navfn potential from the robot
    people: tuple[Person, ...] | None = None  # detected people, robot frame at t
    static_people: np.ndarray | None = None  # (P,) bool, aligned with people: marked static
    human_layers: np.ndarray | None = None  # (H, W) uint8 CoHAN static + visibility layers
    proxemic: np.ndarray | None = None  # (H, W) uint8 ProxemicLayer
    social_layers: np.ndarray | None = None  # (K, H, W) uint8, one per planner time step
    timed_path: np.ndarray | None = None  # (M, 3) x_m, y_m, t_s along the lattice arcs
    lattice_states: np.ndarray | None = None  # (N, 6) x, y, theta, v, omega, t_s
    expansions: int | None = None  # A* node expansions spent
    hateb_robot_band: np.ndarray | None = None  # (N, 4) x_m, y_m, theta_rad, dt_s
    hateb_human_bands: tuple[np.ndarray, ...] | None = None  # per human, (N, 4) as above
    hybrid: HybridVote | None = None  # the hybrid's vote and candidate paths
    checkpoint: str | None = None  # name of the checkpoint the networks came from

    def names(self) -> tuple[str, ...]:
        """The layers present (not None), in field order."""
        return tuple(n for n in LAYER_NAMES if getattr(self, n) is not None)

    def only(self, names: Iterable[str]) -> PlanLayers:
        """A copy holding only the named layers (e.g. those a bird's-eye view asked for)."""
        if isinstance(names, str):  # a bare string would be split into letters
            raise TypeError(f"PlanLayers.only takes layer names, not the string {names!r}")
        keep = set(names)
        unknown = sorted(keep - set(LAYER_NAMES))
        if unknown:
            msg = f"unknown plan layer(s) {', '.join(unknown)} (layers: {', '.join(LAYER_NAMES)})"
            raise ValueError(msg)
        return PlanLayers(**{n: getattr(self, n) for n in LAYER_NAMES if n in keep})


LAYER_NAMES: tuple[str, ...] = tuple(f.name for f in dataclasses.fields(PlanLayers))


@dataclass(frozen=True)
class PlanResult:
    """A planner's answer for one scenario (see the module docstring for the statuses).

    Validated on construction: ``path_robot`` is stored as a finite (N, 2) float64 array,
    empty exactly when ``status`` is ``"failed"``; ``reason`` is empty exactly when ``"ok"``.
    """

    path_robot: np.ndarray  # (N, 2) metres, robot frame at t (x forward, y left)
    duration_s: float  # wall time the planner took
    status: PlanStatus = field(default="ok", kw_only=True)
    reason: str = field(default="", kw_only=True)  # why partial / failed; "" when ok
    layers: PlanLayers = field(default_factory=PlanLayers, kw_only=True)

    def __post_init__(self) -> None:
        if self.status not in PLAN_STATUSES:
            msg = f"PlanResult.status must be one of {PLAN_STATUSES}, got {self.status!r}"
            raise ValueError(msg)
        path = np.asarray(self.path_robot, dtype=np.float64)
        if path.size == 0:
            path = path.reshape(0, 2)
        if path.ndim != 2 or path.shape[1] != 2:
            msg = f"PlanResult.path_robot must be (N, 2), got shape {path.shape}"
            raise ValueError(msg)
        if not np.isfinite(path).all():
            raise ValueError("PlanResult.path_robot has non-finite points")
        object.__setattr__(self, "path_robot", path)
        if (path.shape[0] == 0) != (self.status == "failed"):
            msg = (
                f"PlanResult: status {self.status!r} with {path.shape[0]} path points "
                "(a failed plan has an empty path, any other a non-empty one)"
            )
            raise ValueError(msg)
        if (self.status == "ok") == bool(self.reason.strip()):
            msg = (
                f"PlanResult.reason must be empty when ok and say why otherwise "
                f"(status {self.status!r}, reason {self.reason!r})"
            )
            raise ValueError(msg)
        if not (math.isfinite(self.duration_s) and self.duration_s >= 0):
            msg = f"PlanResult.duration_s must be finite and >= 0, got {self.duration_s}"
            raise ValueError(msg)
        if not isinstance(self.layers, PlanLayers):
            msg = f"PlanResult.layers must be PlanLayers, got {type(self.layers).__name__}"
            raise TypeError(msg)

    @property
    def failed(self) -> bool:
        return self.status == "failed"

    @classmethod
    def failure(
        cls, reason: str, duration_s: float, layers: PlanLayers | None = None
    ) -> PlanResult:
        """A failed plan: no path, and why."""
        return cls(
            np.zeros((0, 2)),
            duration_s,
            status="failed",
            reason=reason,
            layers=layers or PlanLayers(),
        )

    def with_layers(self, names: Iterable[str]) -> PlanResult:
        """The same result carrying only the named layers."""
        return dataclasses.replace(self, layers=self.layers.only(names))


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


# Field metadata of a parameter that does not change a planner's results (e.g. the torch device
# of a learned planner): ``field(default="cpu", metadata=NOT_HASHED)``. It is left out of
# config_hash, so it never splits one set of results into two planner configs.
NOT_HASHED: Mapping[str, Any] = {"hashed": False}


def config_hash(planner: str, config: Any) -> str:
    """Stable hash of (planner name, parameters less NOT_HASHED ones): results are keyed on it."""
    hashed = _drop_unhashed(config, config_dict(config))
    blob = json.dumps({"planner": planner, "config": hashed}, sort_keys=True)
    return hashlib.sha256(blob.encode()).hexdigest()


def _drop_unhashed(config: Any, data: dict[str, Any]) -> dict[str, Any]:
    out = dict(data)
    for f in dataclasses.fields(config):
        if not f.metadata.get("hashed", True):
            out.pop(f.name, None)
            continue
        value = getattr(config, f.name)
        if dataclasses.is_dataclass(value) and not isinstance(value, type):
            out[f.name] = _drop_unhashed(value, out[f.name])
    return out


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
