"""The paper's hybrid planner: a classifier gates between move_base and a D^N-trained BC.

For each scenario on its own (no memory; hysteresis and safety overrides live in
``server.learn.switching`` and playback): the classifier gives p_compliant, its estimate that
move_base's plan is socially compliant here (c_t = 1); if ``p_compliant >= threshold`` the
plan is move_base's, else the BC's. Both candidates are always computed and returned in the
layers, so playback can switch on its own schedule::

    layers = {"vote": "move_base" | "bc", "p_compliant": float,
              "paths": {"move_base": (N, 2), "bc": (K + 1, 2)}, "costmap": move_base's,
              "failed": True only when the chosen move_base plan failed}

When the vote is move_base and navfn failed, the result is move_base's failure marker (an
empty path), exactly as move_base alone would give: the hybrid does not hide failures.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field
from typing import ClassVar

import torch

from server.data.scenarios import Scenario
from server.planners.base import PlanResult, check_spacing, densify_path
from server.planners.bc import bc_waypoints, load_nets, net_inputs
from server.planners.move_base import MoveBaseConfig, MoveBasePlanner


@dataclass(frozen=True)
class HybridConfig:
    """Parameters of the hybrid planner."""

    checkpoint: str = ""  # name or id of a hybrid checkpoint (classifier + D^N BC); required
    threshold: float = 0.5  # p_compliant at or above which move_base's plan is used
    device: str = "cpu"  # torch device for inference
    spacing_m: float = 0.05  # m; BC's K waypoints are densified to this (0: raw waypoints)
    move_base: MoveBaseConfig = field(default_factory=MoveBaseConfig)  # the geometric planner

    def __post_init__(self) -> None:
        if not 0.0 <= self.threshold <= 1.0:
            raise ValueError(f"threshold must be within [0, 1] (got {self.threshold})")
        check_spacing(self.spacing_m)


class HybridPlanner:
    """move_base when the classifier trusts it, BC otherwise."""

    name: ClassVar[str] = "hybrid"
    Config = HybridConfig

    def __init__(self, config: HybridConfig | None = None) -> None:
        self.config = config or HybridConfig()
        self._nets = load_nets(self.config.checkpoint, ("hybrid",), self.config.device)
        self._move_base = MoveBasePlanner(self.config.move_base)

    @torch.no_grad()
    def p_compliant(
        self, scenario: Scenario, inputs: tuple[torch.Tensor, torch.Tensor] | None = None
    ) -> float:
        """The classifier's probability that move_base is compliant on this scenario
        (``inputs``: the classifier's (BEV, state) tensors when already built)."""
        net = self._nets.nets["classifier"]
        if inputs is None:
            inputs = net_inputs(scenario, self._nets.bev["classifier"], self.config.device)
        return float(torch.softmax(net(*inputs).double(), dim=1)[0, 1])

    def plan(self, scenario: Scenario) -> PlanResult:
        t0 = time.perf_counter()
        dev = self.config.device
        bc_in = net_inputs(scenario, self._nets.bev["bc"], dev)
        bc_path = densify_path(bc_waypoints(self._nets.nets["bc"], bc_in), self.config.spacing_m)
        same_bev = self._nets.bev["classifier"] == self._nets.bev["bc"]
        p = self.p_compliant(scenario, bc_in if same_bev else None)
        mb = self._move_base.plan(scenario)
        vote = "move_base" if p >= self.config.threshold else "bc"
        path = mb.path_robot if vote == "move_base" else bc_path
        layers = {
            "vote": vote,
            "p_compliant": p,
            "paths": {"move_base": mb.path_robot, "bc": bc_path},
            "costmap": mb.layers.get("costmap"),
            "failed": bool(vote == "move_base" and mb.layers.get("failed", False)),
            "checkpoint": self._nets.name,
        }
        return PlanResult(path, time.perf_counter() - t0, layers)
