"""The straight-line baseline: start -> goal, sampled every ``spacing_m``.

It ignores obstacles and people, so its Hausdorff distance to the demonstration measures how
far from straight the human drove. Useful as a floor for every other planner.
"""

from __future__ import annotations

import time
from dataclasses import dataclass
from typing import ClassVar

import numpy as np

from server.data.scenarios import Scenario
from server.planners.base import PlanResult

MIN_SPACING_M = 0.005  # m


@dataclass(frozen=True)
class StraightLineConfig:
    """Parameters of the straight-line baseline."""

    spacing_m: float = 0.05  # m between path points (the costmap resolution of later planners)

    def __post_init__(self) -> None:
        # Bounded below: 1e-7 m would ask for 10^8 points (a hung request, not an answer).
        if not self.spacing_m >= MIN_SPACING_M:
            msg = f"spacing_m must be >= {MIN_SPACING_M} m (got {self.spacing_m})"
            raise ValueError(msg)


def straight_line(goal_robot: np.ndarray, spacing_m: float) -> np.ndarray:
    """(N, 2) points from the origin to ``goal_robot`` inclusive, at most ``spacing_m`` apart."""
    goal = np.asarray(goal_robot, dtype=np.float64)
    n = max(int(np.ceil(np.linalg.norm(goal) / spacing_m)), 1) + 1
    return np.linspace(0.0, 1.0, n)[:, None] * goal[None, :]


class StraightLinePlanner:
    """Start -> goal in a straight line."""

    name: ClassVar[str] = "straight_line"
    Config = StraightLineConfig

    def __init__(self, config: StraightLineConfig | None = None) -> None:
        self.config = config or StraightLineConfig()

    def plan(self, scenario: Scenario) -> PlanResult:
        t0 = time.perf_counter()
        path = straight_line(scenario.goal_robot, self.config.spacing_m)
        return PlanResult(path_robot=path, duration_s=time.perf_counter() - t0)
