"""CoHAN (Singamaneni, Favier, Alami, IROS 2021): global_planner on a costmap with human layers.

Pipeline (planners.md §4.1):

1. People at t from ``detect_people`` (the ``/tracked_humans`` stand-in).
2. ``human_filter.py``: scan points behind each person (their 0.4 m disk seen from the sensor,
   the person's position back-extrapolated at constant velocity to each scan's time) are
   dropped, so the obstacle layer does not mark people.
3. costmap_2d: obstacle layer -> inflation -> StaticHumanLayer -> HumanVisibilityLayer, the human
   layers max-combined after inflation and never inflated (``human_layers.py``).
4. ``global_planner`` (neutral 50, factor 3, lethal 253, Dijkstra + quadratic potential,
   gradient path; §1.7) from the robot to the goal. **The scored path is this global plan.**
5. Optional (``local_optimisation``, default False because it costs ~10x the global plan and does
   not change the scored path): HATEB (``hateb.py``) on the first 3 m of the plan with elastic
   bands for the 2 nearest visible moving humans, returned in ``layers.hateb_robot_band`` and
   ``layers.hateb_human_bands`` (also available on its own through ``CohanPlanner.rollout``).

Choices where the ROS stack has no offline counterpart (documented deviations):
- Which humans the layers mark. ROS: twist |vx| + |vy| + |w| < 1e-4 and HATEB state STATIC
  (exact in simulation). A tracked velocity is never exactly 0, so here a human is static when
  |vx| + |vy| < ``static_speed_mps`` (0.2 m/s, above the detector's velocity noise on standing
  people, below walking speed). The ">1 s without HATEB states: mark all humans" reset is not
  modelled.
- Heading. The layers need the human's body orientation, which a LiDAR track does not give; a
  static human is taken to face the robot, so the visibility layer marks the side away from it.
- Human filter: points inside the person's angular wedge and no closer than ``d - r`` are
  dropped (ROS NaNs the whole wedge unless its middle beam is occluded; nearer points here are
  the occluders and are kept).
- No plan (goal unreachable): ``status="failed"`` with an empty path and the cause in
  ``reason`` (the robot would not move), scored like any failed plan (Hausdorff = inf).
"""

from __future__ import annotations

import dataclasses
import time
from dataclasses import dataclass, field
from functools import partial
from typing import ClassVar

import numpy as np

from server.data.scenarios import Scenario
from server.perception.people import PeopleDetectorConfig, Person, detect_people
from server.planners.base import PlanLayers, PlanResult
from server.planners.costmap import (
    Costmap,
    CostmapConfig,
    build_costmap,
    footprint_for,
    sensor_origins,
)
from server.planners.hateb import (
    DistanceField,
    HatebBands,
    HatebConfig,
    optimise_bands,
    select_humans,
)
from server.planners.human_layers import (
    HUMAN_VISIBILITY_LAYER,
    STATIC_HUMAN_LAYER,
    HumanLayerConfig,
    apply_human_layers,
    static_human_mask,
)
from server.planners.navfn import global_planner_costs, no_plan_reason, plan_on_costmap


@dataclass(frozen=True)
class CohanConfig:
    """CoHAN parameters: global_planner (GlobalPlanner.cfg), human layers (HumanLayer.cfg,
    HumanVLayer.cfg), HATEB (HATebLocalPlannerReconfigure.cfg)."""

    # global_planner, §1.7
    neutral_cost: int = 50
    cost_factor: float = 3.0
    lethal_cost: int = 253
    allow_unknown: bool = True
    # human_layers, §4.2
    static_layer: HumanLayerConfig = STATIC_HUMAN_LAYER  # amplitude 150, radius 1.5 m
    visibility_layer: HumanLayerConfig = HUMAN_VISIBILITY_LAYER  # amplitude 254, radius 1.5 m
    static_speed_mps: float = 0.2  # m/s, |vx| + |vy| below this = static (ROS 1e-4, see doc)
    # human_filter.py
    filter_humans_from_scans: bool = True
    human_filter_radius_m: float = 0.4  # m
    # HATEB local optimisation (off by default: not part of the scored path)
    local_optimisation: bool = False
    hateb: HatebConfig = field(default_factory=HatebConfig)
    costmap: CostmapConfig = field(default_factory=CostmapConfig)  # jackal_navigation (§5)
    people: PeopleDetectorConfig = field(default_factory=PeopleDetectorConfig)

    def __post_init__(self) -> None:
        if not (0 < self.lethal_cost <= 254 and self.cost_factor > 0 and self.neutral_cost >= 0):
            msg = "need 0 < lethal_cost <= 254, cost_factor > 0, neutral_cost >= 0"
            raise ValueError(msg)
        if self.static_speed_mps < 0 or self.human_filter_radius_m < 0:
            msg = "static_speed_mps and human_filter_radius_m must be >= 0"
            raise ValueError(msg)


def people_array(people: list[Person]) -> np.ndarray:
    """(n, 4) x, y, vx, vy in the robot frame at t."""
    if not people:
        return np.zeros((0, 4))
    return np.array([[p.x_m, p.y_m, p.vx_mps, p.vy_mps] for p in people], dtype=np.float64)


def filter_people_from_scans(
    scenario: Scenario, people_xyv: np.ndarray, radius_m: float
) -> Scenario:
    """The scenario without the scan points each person hides (CoHAN ``human_filter.py``).

    Per scan, the person is placed at ``xy + v * scan_dt`` and every point whose bearing from
    the sensor is within ``asin(r / d)`` of the person's and whose range is at least ``d - r``
    is dropped (``r`` = ``radius_m``, ``d`` = sensor-person distance).
    """
    xyv = np.asarray(people_xyv, dtype=np.float64).reshape(-1, 4)
    if xyv.shape[0] == 0 or not scenario.scans_robot:
        return scenario
    origins = sensor_origins(scenario)
    scans = []
    for pts, dt, s in zip(scenario.scans_robot, scenario.scan_dt_s, origins, strict=True):
        h = xyv[:, :2] + xyv[:, 2:4] * float(dt) - s  # (n, 2) sensor -> person
        d = np.linalg.norm(h, axis=1)
        half = np.where(
            d > radius_m, np.arcsin(np.minimum(radius_m / np.maximum(d, 1e-9), 1)), np.pi / 2
        )
        p = pts[:, :2].astype(np.float64) - s
        rng = np.linalg.norm(p, axis=1)
        rel = np.arctan2(p[:, 1], p[:, 0])[:, None] - np.arctan2(h[:, 1], h[:, 0])[None, :]
        rel = np.abs((rel + np.pi) % (2 * np.pi) - np.pi)
        hidden = ((rel <= half[None, :]) & (rng[:, None] >= (d - radius_m)[None, :])).any(axis=1)
        scans.append(pts[~hidden])
    return dataclasses.replace(scenario, scans_robot=tuple(scans))


def robot_velocity(scenario: Scenario) -> tuple[float, float]:
    """(v m/s, omega rad/s) at t from the odometry history (last sample; omega from yaw)."""
    hist = np.asarray(scenario.odom_history_robot, dtype=np.float64)
    if hist.shape[0] == 0:
        return 0.0, 0.0
    v = float(hist[-1, 4])
    if hist.shape[0] < 2 or hist[-1, 0] - hist[-2, 0] <= 0:
        return v, 0.0
    dyaw = (hist[-1, 3] - hist[-2, 3] + np.pi) % (2 * np.pi) - np.pi
    return v, float(dyaw / (hist[-1, 0] - hist[-2, 0]))


@dataclass(frozen=True)
class CohanMaps:
    """What the global stage produced for one scenario."""

    costmap: Costmap  # with the human layers
    human_layers: np.ndarray  # (H, W) uint8, both layers max-combined (before the master)
    people: tuple[Person, ...]  # the tracked humans, robot frame at t
    people_xyv: np.ndarray  # (n, 4) x, y, vx, vy of ``people``, same order
    static: np.ndarray  # (n,) bool: the humans the layers marked
    path_robot: np.ndarray | None  # global plan, None when unreachable
    no_plan_reason: str = ""  # why path_robot is None


class CohanPlanner:
    """CoHAN: global_planner over costmap_2d + StaticHumanLayer + HumanVisibilityLayer."""

    name: ClassVar[str] = "cohan"
    Config = CohanConfig

    def __init__(self, config: CohanConfig | None = None) -> None:
        self.config = config or CohanConfig()

    def global_stage(self, scenario: Scenario, *, people: list[Person] | None = None) -> CohanMaps:
        """People, costmap with human layers and the global plan."""
        cfg = self.config
        if people is None:
            people = detect_people(scenario, cfg.people)
        xyv = people_array(people)
        scan_scenario = scenario
        if cfg.filter_humans_from_scans:
            scan_scenario = filter_people_from_scans(scenario, xyv, cfg.human_filter_radius_m)
        inflated = build_costmap(scan_scenario, cfg.costmap, footprint_for(scenario.robot))
        static = static_human_mask(xyv[:, 2:4], cfg.static_speed_mps)
        xy = xyv[static, :2]
        yaw = np.arctan2(-xy[:, 1], -xy[:, 0])  # a static human faces the robot
        costmap, layer = apply_human_layers(
            inflated, xy, yaw, (cfg.static_layer, cfg.visibility_layer)
        )
        costs_fn = partial(
            global_planner_costs,
            neutral=cfg.neutral_cost,
            factor=cfg.cost_factor,
            lethal=cfg.lethal_cost,
            allow_unknown=cfg.allow_unknown,
        )
        path = plan_on_costmap(costmap, scenario.goal_robot, costs_fn=costs_fn)
        reason = ""
        if path is None:
            reason = "global_planner: " + no_plan_reason(
                costmap, scenario.goal_robot, costs_fn=costs_fn
            )
        return CohanMaps(costmap, layer, tuple(people), xyv, static, path, reason)

    def local_stage(self, scenario: Scenario, maps: CohanMaps) -> HatebBands | None:
        """HATEB bands on the global plan's first metres; None without a plan."""
        if maps.path_robot is None:
            return None
        cfg = self.config.hateb
        field_ = DistanceField.from_costmap(maps.costmap)
        chosen = select_humans(maps.people_xyv, field_, cfg, self.config.static_speed_mps)
        return optimise_bands(
            maps.path_robot,
            maps.people_xyv[chosen],
            maps.costmap,
            cfg,
            robot_vel=robot_velocity(scenario),
        )

    def rollout(
        self, scenario: Scenario, *, people: list[Person] | None = None
    ) -> HatebBands | None:
        """The HATEB robot and human bands for the scenario (None when there is no plan)."""
        return self.local_stage(scenario, self.global_stage(scenario, people=people))

    def plan(self, scenario: Scenario, *, people: list[Person] | None = None) -> PlanResult:
        """The global plan; ``people`` overrides the detector (tests)."""
        t0 = time.perf_counter()
        maps = self.global_stage(scenario, people=people)
        layers = PlanLayers(
            costmap=maps.costmap,
            people=maps.people,
            static_people=maps.static,
            human_layers=maps.human_layers,
        )
        if maps.path_robot is None:
            return PlanResult.failure(maps.no_plan_reason, time.perf_counter() - t0, layers)
        if self.config.local_optimisation:
            bands = self.local_stage(scenario, maps)
            if bands is not None:
                layers = dataclasses.replace(
                    layers, hateb_robot_band=bands.robot, hateb_human_bands=bands.humans
                )
        return PlanResult(maps.path_robot, time.perf_counter() - t0, layers=layers)
