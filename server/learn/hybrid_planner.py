"""The paper's hybrid planner: a classifier gates between move_base and a D^N-trained BC.

For each scenario on its own (no memory; hysteresis and safety overrides live in
``server.learn.switching`` and playback): the classifier gives p_compliant, its estimate that
move_base's plan is socially compliant here (c_t = 1); if ``p_compliant >= threshold`` the
plan is move_base's, else the BC's. Both candidates are always computed and returned in the
layers, so playback can switch on its own schedule::

    layers.hybrid = HybridVote(vote="move_base" | "bc", p_compliant=float,
                               paths={"move_base": (N, 2), "bc": (K + 1, 2)})
    layers.costmap, layers.potential = move_base's; layers.checkpoint = the checkpoint name

The result's status and reason are the chosen candidate's: when the vote is move_base and
navfn failed, the result is move_base's failure (an empty path and its reason), exactly as
move_base alone would give, so the hybrid does not hide failures. A failed candidate's path
in ``layers.hybrid.paths`` is empty (0, 2).
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field, replace
from typing import ClassVar

import numpy as np
import torch
from sqlalchemy.engine import Engine
from sqlmodel import Session

from server.data.scenarios import Scenario
from server.learn.bc_planner import bc_waypoints, load_nets, net_inputs
from server.learn.checkpoints import bind_to_dataset
from server.planners.base import (
    NOT_HASHED,
    HybridVote,
    PlanLayers,
    PlanResult,
    check_spacing,
    densify_path,
)
from server.planners.move_base import MoveBaseConfig, MoveBasePlanner


@dataclass(frozen=True)
class HybridConfig:
    """Parameters of the hybrid planner."""

    checkpoint: str = ""  # name or id of a hybrid checkpoint ("" : the newest hybrid one)
    checkpoint_sha256: str = ""  # content hash the checkpoint must have ("" : set when built)
    threshold: float = 0.5  # p_compliant at or above which move_base's plan is used
    device: str = field(default="cpu", metadata=NOT_HASHED)  # torch device for inference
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
    checkpoint_kind: ClassVar[str] = "hybrid"  # what an empty ``checkpoint`` resolves to

    def __init__(self, config: HybridConfig | None = None) -> None:
        config = config or HybridConfig()
        self._nets, self.checkpoint_info = load_nets(
            config.checkpoint, ("hybrid",), config.device, sha256=config.checkpoint_sha256
        )
        # Pinned to the loaded content (see server.learn.bc_planner): results are keyed on it.
        self.config = replace(
            config, checkpoint=self.checkpoint_info.name, checkpoint_sha256=self._nets.content_hash
        )
        self._move_base = MoveBasePlanner(self.config.move_base)

    def bind_to_dataset(self, engine: Engine | Session, dataset: str | int) -> HybridPlanner:
        """This planner, or built without a ``checkpoint`` parameter, the same on the newest
        checkpoint of ``dataset`` (batch evaluation calls it without importing this layer)."""
        return bind_to_dataset(self, engine, dataset)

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
        bc_reason = ""
        if not np.isfinite(bc_path).all():
            bc_reason = f"checkpoint '{self._nets.name}' predicted non-finite waypoints"
            bc_path = np.zeros((0, 2))
        layers = PlanLayers(
            costmap=mb.layers.costmap,
            potential=mb.layers.potential,
            hybrid=HybridVote(
                vote=vote, paths={"move_base": mb.path_robot, "bc": bc_path}, p_compliant=p
            ),
            checkpoint=self._nets.name,
        )
        dt = time.perf_counter() - t0
        if vote == "move_base":
            return PlanResult(mb.path_robot, dt, status=mb.status, reason=mb.reason, layers=layers)
        if bc_reason:
            return PlanResult.failure(bc_reason, dt, layers)
        return PlanResult(bc_path, dt, layers=layers)
