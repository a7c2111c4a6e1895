"""move_base with social_navigation_layers' ProxemicLayer fed by our LiDAR people detector.

The ROS stack this mirrors (planners.md §2): ``leg_detector`` -> ``people_velocity_tracker`` ->
``/people`` -> ``ProxemicLayer`` in the global costmap -> navfn. Here ``detect_people`` stands
in for the first two and the layer is max-combined into the master grid after inflation
(``build_costmap(..., extra_layers=[proxemic])``), so people's soft costs are never inflated;
navfn then plans exactly as in ``move_base``. The result is navfn's global plan; a navfn
failure gives ``status="failed"`` (a (0, 2) path and the cause), as ``MoveBasePlanner`` does.
"""

from __future__ import annotations

import dataclasses
import time
from dataclasses import dataclass, field
from typing import ClassVar

import numpy as np

from server.data.scenarios import Scenario
from server.perception.people import PeopleDetectorConfig, detect_people
from server.planners.base import PlanLayers, PlanResult
from server.planners.costmap import build_costmap, costmap_window
from server.planners.move_base import MoveBaseConfig
from server.planners.navfn import navfn_costs, no_plan_reason, plan_with_potential
from server.planners.social_layers import ProxemicConfig, proxemic_layer


@dataclass(frozen=True)
class MoveBaseSocialConfig(MoveBaseConfig):
    """move_base's fields (inherited) + ProxemicLayer.cfg defaults + the people detector."""

    proxemic_amplitude: float = 77.0  # peak cost
    proxemic_covariance: float = 0.25  # m^2 (a variance: sigma 0.5 m)
    proxemic_cutoff: float = 10.0  # smallest cost written
    proxemic_factor: float = 5.0  # front variance scale per m/s
    detector: PeopleDetectorConfig = field(default_factory=PeopleDetectorConfig)

    def __post_init__(self) -> None:
        super().__post_init__()
        self.proxemic()  # validates the proxemic fields

    def proxemic(self) -> ProxemicConfig:
        return ProxemicConfig(
            amplitude=self.proxemic_amplitude,
            covariance=self.proxemic_covariance,
            cutoff=self.proxemic_cutoff,
            factor=self.proxemic_factor,
        )


class MoveBaseSocialPlanner:
    """navfn global plan on costmap_2d + ProxemicLayer around the detected people."""

    name: ClassVar[str] = "move_base_social"
    Config = MoveBaseSocialConfig

    def __init__(self, config: MoveBaseSocialConfig | None = None) -> None:
        self.config = config or MoveBaseSocialConfig()

    def plan(self, scenario: Scenario) -> PlanResult:
        t0 = time.perf_counter()
        cfg = self.config
        cm_cfg = cfg.costmap_config()
        people = detect_people(scenario, cfg.detector)
        origin, shape = costmap_window(scenario.goal_robot, cm_cfg)
        proxemic = proxemic_layer(people, origin, shape, cm_cfg.resolution_m, cfg.proxemic())
        costmap = build_costmap(
            scenario, cm_cfg, cfg.footprint(scenario.robot), extra_layers=[proxemic]
        )

        def costs_fn(c: np.ndarray) -> np.ndarray:
            return navfn_costs(
                c, neutral=cfg.neutral_cost, factor=cfg.cost_factor, allow_unknown=cfg.allow_unknown
            )

        out = plan_with_potential(costmap, scenario.goal_robot, costs_fn=costs_fn)
        layers = PlanLayers(costmap=costmap, people=tuple(people), proxemic=proxemic)
        if out is None:
            reason = "navfn: " + no_plan_reason(costmap, scenario.goal_robot, costs_fn=costs_fn)
            return PlanResult.failure(reason, time.perf_counter() - t0, layers)
        path, pot = out
        layers = dataclasses.replace(layers, potential=pot)
        return PlanResult(path, time.perf_counter() - t0, layers=layers)
