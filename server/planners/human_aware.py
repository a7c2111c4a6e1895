"""Kollmitz et al. (ECMR 2015): time-dependent lattice planning over layered social costs.

Pipeline (planners.md §3): people are predicted with constant velocity (0.5 s x 20 steps,
``people_prediction``), each planner time step gets its own social cost layer
(``dynamic_social_costmap::SocialLayers``, §3.2) and ``lattice_planner/TBPlanner`` searches
(x, y, θ, v, ω, t) with A* over ``max(static, social(t_parent))`` (§3.3, ``lattice.py``).
Defaults are the shipped ``global_planner_params.yaml`` / ``SocialCostmap.cfg`` values.

Deviations from the ROS original, all deliberate:

- The 0.48 s wall-clock ``planning_timeout`` is replaced by a deterministic budget of
  ``max_expansions`` node expansions; when it runs out the result is, as in ROS, the best
  state in goal tolerance, else the top of the open list: ``status="partial"``, scored as
  planned, with the reason and the remaining distance to the goal.
- When the static costmap has no route at all from the robot to the goal (the heuristic wave
  from the goal never reaches the robot's cell, e.g. a goal enclosed by obstacles), no search
  is run and the plan is ``status="failed"``: with an infinite heuristic everywhere, A* would
  only spend its budget wandering, and the wandering is no plan. A search that cannot leave
  the start (every first edge blocked) fails too.
- Planning starts at the scenario time t from rest (ROS starts ``planning_timeout`` in the
  future and, on first planning, from a zero velocity too); prediction stamps are 0, 0.5, ...
- Scenarios carry no goal heading, so ``yaw_goal_tolerance`` applies only when a goal yaw is
  given (``plan_timed(goal_yaw_rad=...)``); the planner itself accepts any final heading.
- ``hold_last_layer`` False (not the default) drops social costs after the lookahead
  instead of freezing people at their 7.5 s prediction. Without 2 Hz replanning a person
  walking ahead can freeze on the goal, which then stays lethal for the whole search.
- ``pad_forbidden_radius`` (default on) widens the social layers' lethal disk by the robot's
  inscribed radius. TBPlanner checks only the robot's centre cell, so with the verbatim
  0.3 m disk the robot body could overlap a predicted person; static obstacles get the same
  padding from costmap inflation. Set it False for the verbatim behaviour.
- The heuristic is an exact 8-connected Dijkstra (heap) instead of navfn's threshold-buffer
  wavefront, which approximates the same order.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field
from typing import ClassVar

import numba as nb
import numpy as np

from server.data.scenarios import Scenario
from server.perception.people import PeopleDetectorConfig, Person, detect_people
from server.planners.base import PlanLayers, PlanResult
from server.planners.costmap import CostmapConfig, build_costmap, footprint_for
from server.planners.lattice import (
    POT_HIGH,
    LatticeParams,
    densify,
    dijkstra_heuristic,
    heuristic_neutral_cost,
    lattice_astar,
    pack_params,
)

LETHAL_OBSTACLE = 254


@dataclass(frozen=True)
class HumanAwareConfig:
    """Kollmitz et al. parameters; ROS defaults (planners.md §3), units in comments."""

    # people_prediction/constant_velocity_prediction.cpp
    prediction_time_resolution_s: float = 0.5  # s between predicted poses
    num_predictions: int = 20  # predicted poses per person (10 s)
    # dynamic_social_costmap/cfg/SocialCostmap.cfg
    amplitude: float = 225.0  # peak cost A (amplitude_multiplicator)
    cutoff_amplitude: float = 10.0  # Gaussian values below it -> 0
    variance_x_m2: float = 0.25  # m², along the walking direction
    variance_y_m2: float = 0.2  # m², sideways
    offset_x_m: float = 0.2  # m, peak shifted forward along the heading
    offset_y_m: float = 0.0  # m, sideways shift of the peak
    forbidden_radius_m: float = 0.3  # m, cells closer to the person -> LETHAL 254
    amplitude_time_factor: float = 0.0  # per time step, A_i = (1 + i·f)·A
    variance_time_factor: float = 0.0  # per time step, var_i = (1 + i·f)·var, cut shrinks
    forbidden_radius_time_factor: float = 0.0  # per time step, R_i = (1 + i·f)·R
    interpolation_steps: int = 3  # poses inserted between two predictions (dt 0.125 s)
    pad_forbidden_radius: bool = True  # add the footprint's inscribed radius (a deviation)
    hold_last_layer: bool = True  # getCost past the lookahead: last layer (ROS); False = none
    # lattice_planner/config/global_planner_params.yaml (TBPlanner)
    lethal_cost: int = 253  # swept cells at or above it invalidate an edge (INSCRIBED)
    time_cost_factor: float = 200.0  # per 0.5 s step
    step_cost_factor: float = 80.0  # per cell of diagonal distance (code default 20)
    rotation_cost_factor: float = 0.0  # per rad (code default 5)
    environment_cost_factor: float = 1.0  # per unit of swept cell cost
    allow_unknown: bool = False  # may the heuristic wave cross unknown (255) cells
    xy_goal_tolerance_m: float = 0.15  # m
    yaw_goal_tolerance_rad: float = 0.2  # rad, only with an explicit goal yaw
    time_resolution_s: float = 0.5  # s per lattice step
    time_steps_lookahead: int = 15  # visited maps / social layers (7.5 s)
    min_vel_x_mps: float = 0.0  # m/s
    max_vel_x_mps: float = 0.4  # m/s
    acceleration_x_mps2: float = 0.8  # m/s²
    min_vel_phi_radps: float = -0.8  # rad/s
    max_vel_phi_radps: float = 0.8  # rad/s
    acceleration_phi_radps2: float = 1.6  # rad/s² (yaml comment says 0.8; code and yaml 1.6)
    # replaces planning_timeout 0.48 s (wall clock) with a deterministic budget
    max_expansions: int = 200_000  # A* node expansions
    costmap: CostmapConfig = field(default_factory=CostmapConfig)  # static costmap (§5)
    people: PeopleDetectorConfig = field(default_factory=PeopleDetectorConfig)  # detector

    def __post_init__(self) -> None:
        positive = (
            "prediction_time_resolution_s",
            "num_predictions",
            "variance_x_m2",
            "variance_y_m2",
            "time_resolution_s",
            "time_steps_lookahead",
            "max_vel_x_mps",
            "acceleration_x_mps2",
            "acceleration_phi_radps2",
            "max_expansions",
        )
        for name in positive:
            if not getattr(self, name) > 0:
                msg = f"{name} must be > 0 (got {getattr(self, name)})"
                raise ValueError(msg)
        if self.num_predictions < self.time_steps_lookahead + 1:
            msg = "num_predictions must cover time_steps_lookahead + 1 predicted poses"
            raise ValueError(msg)

    def lattice_params(self) -> LatticeParams:
        """The search parameters as the compiled core takes them."""
        return LatticeParams(
            time_resolution_s=self.time_resolution_s,
            min_vel_x_mps=self.min_vel_x_mps,
            max_vel_x_mps=self.max_vel_x_mps,
            acceleration_x_mps2=self.acceleration_x_mps2,
            min_vel_phi_radps=self.min_vel_phi_radps,
            max_vel_phi_radps=self.max_vel_phi_radps,
            acceleration_phi_radps2=self.acceleration_phi_radps2,
            time_cost_factor=self.time_cost_factor,
            step_cost_factor=self.step_cost_factor,
            rotation_cost_factor=self.rotation_cost_factor,
            environment_cost_factor=self.environment_cost_factor,
            lethal_cost=self.lethal_cost,
            xy_goal_tolerance_m=self.xy_goal_tolerance_m,
            yaw_goal_tolerance_rad=self.yaw_goal_tolerance_rad,
            n_time_steps=self.time_steps_lookahead,
            max_expansions=self.max_expansions,
        )


def predict_people(people_xyv: np.ndarray, dt_s: float, n: int) -> np.ndarray:
    """Constant-velocity prediction: (P, 4) x, y, vx, vy -> (n, P, 4), ``p_i = p_0 + i·dt·v``."""
    xyv = np.asarray(people_xyv, dtype=np.float64).reshape(-1, 4)
    t = (np.arange(n) * dt_s)[:, None, None]
    out = np.repeat(xyv[None], n, axis=0)
    out[:, :, :2] += t[:, :, 0:1] * xyv[None, :, 2:4]
    return out


@nb.njit(cache=True)
def _mark_person(
    layer: np.ndarray,
    cx: float,
    cy: float,
    theta: float,
    resolution_m: float,
    amplitude: float,
    cutoff: float,
    var_x: float,
    var_y: float,
    offset_x: float,
    offset_y: float,
    forbidden_m: float,
) -> None:
    """Max-combine one person pose (continuous cell coordinates) into ``layer`` (§3.2)."""
    h, w = layer.shape
    px, py = int(np.floor(cx)), int(np.floor(cy))  # the person's cell
    ct, st = np.cos(theta), np.sin(theta)
    ox = px + (offset_x * ct - offset_y * st) / resolution_m
    oy = py + (offset_x * st + offset_y * ct) / resolution_m
    if cutoff > 0.0 and amplitude > cutoff:
        r_cut = max(
            np.sqrt(-2.0 * var_x * np.log(cutoff / amplitude)),
            np.sqrt(-2.0 * var_y * np.log(cutoff / amplitude)),
        )
    else:
        r_cut = 0.0
    r_cut = max(r_cut, forbidden_m)
    n = int(r_cut / resolution_m) + 1
    oxi, oyi = int(np.floor(ox)), int(np.floor(oy))
    for r in range(max(min(oyi, py) - n, 0), min(max(oyi, py) + n + 1, h)):
        for c in range(max(min(oxi, px) - n, 0), min(max(oxi, px) + n + 1, w)):
            if np.hypot(c - px, r - py) * resolution_m < forbidden_m:
                cost = LETHAL_OBSTACLE
            else:
                dx, dy = (c - ox) * resolution_m, (r - oy) * resolution_m
                mx = dx * ct + dy * st
                my = -dx * st + dy * ct
                g = amplitude * np.exp(-(mx * mx / (2.0 * var_x) + my * my / (2.0 * var_y)))
                cost = 0 if g < cutoff else min(int(g), LETHAL_OBSTACLE)
            if cost > layer[r, c]:
                layer[r, c] = cost


def social_layers(
    predictions: np.ndarray,
    shape: tuple[int, int],
    resolution_m: float,
    origin_xy_robot: tuple[float, float],
    config: HumanAwareConfig,
    forbidden_padding_m: float = 0.0,
) -> np.ndarray:
    """(K, H, W) uint8 social cost, layer k for prediction step k -> k+1 (§3.2).

    ``predictions`` is (n, P, 4) x, y, vx, vy in the robot frame. Poses are interpolated at
    ``interpolation_steps`` points between consecutive predictions (both ends included), the
    heading between ``atan2(v_k)`` and ``atan2(v_k+1)``.
    """
    n_layers = config.time_steps_lookahead
    layers = np.zeros((n_layers, *shape), dtype=np.uint8)
    origin = np.asarray(origin_xy_robot, dtype=np.float64)
    fracs = np.arange(config.interpolation_steps + 2) / (config.interpolation_steps + 1)
    for i in range(n_layers):
        amp = float(np.clip((1 + i * config.amplitude_time_factor) * config.amplitude, 0, 254))
        cut = (1 - i * config.variance_time_factor) * config.cutoff_amplitude
        var_x = (1 + i * config.variance_time_factor) * config.variance_x_m2
        var_y = (1 + i * config.variance_time_factor) * config.variance_y_m2
        forbidden = (1 + i * config.forbidden_radius_time_factor) * config.forbidden_radius_m
        forbidden += forbidden_padding_m
        for a, b in zip(predictions[i], predictions[i + 1], strict=True):
            th_a, th_b = np.arctan2(a[3], a[2]), np.arctan2(b[3], b[2])
            dth = np.arctan2(np.sin(th_b - th_a), np.cos(th_b - th_a))
            for f in fracs:
                xy_cells = (a[:2] + f * (b[:2] - a[:2]) - origin) / resolution_m
                _mark_person(
                    layers[i],
                    float(xy_cells[0]),
                    float(xy_cells[1]),
                    float(th_a + f * dth),
                    resolution_m,
                    amp,
                    cut,
                    var_x,
                    var_y,
                    config.offset_x_m,
                    config.offset_y_m,
                    forbidden,
                )
    return layers


def outline_map(cost_u8: np.ndarray) -> np.ndarray:
    """A copy with the border set LETHAL (``outlineMap``), so no edge leaves the grid."""
    out = cost_u8.copy()
    out[0, :] = out[-1, :] = out[:, 0] = out[:, -1] = LETHAL_OBSTACLE
    return out


@dataclass(frozen=True)
class TimedPlan:
    """What ``plan_timed`` found."""

    states: np.ndarray  # (N, 6) x, y, θ, v, ω, t_s lattice states every time_resolution_s
    timed_path: np.ndarray  # (M, 3) x, y, t_s densified along the arcs
    reached_goal: bool
    expansions: int
    social_layers: np.ndarray  # (K, H, W) uint8
    heuristic: np.ndarray  # (H, W) float64 cost-to-goal
    no_route: bool = False  # the static heuristic never reaches the start: nothing searched


def plan_timed(
    cost_u8: np.ndarray,
    resolution_m: float,
    origin_xy_robot: tuple[float, float],
    goal_robot: np.ndarray,
    people_xyv: np.ndarray,
    config: HumanAwareConfig,
    *,
    inscribed_radius_m: float = 0.0,
    start_pose: tuple[float, float, float] = (0.0, 0.0, 0.0),
    goal_yaw_rad: float | None = None,
) -> TimedPlan:
    """Plan from ``start_pose`` (at rest, t = 0) to ``goal_robot`` on a static uint8 costmap.

    ``people_xyv`` is (P, 4) x, y, vx, vy in the robot frame at t = 0.
    """
    cost = outline_map(np.ascontiguousarray(cost_u8, dtype=np.uint8))
    shape = (int(cost.shape[0]), int(cost.shape[1]))
    origin = np.asarray(origin_xy_robot, dtype=np.float64)
    predictions = predict_people(
        people_xyv, config.prediction_time_resolution_s, config.num_predictions
    )
    padding = inscribed_radius_m if config.pad_forbidden_radius else 0.0
    social = social_layers(
        predictions, shape, resolution_m, (origin[0], origin[1]), config, padding
    )
    searched = social
    if not config.hold_last_layer:  # an empty layer read by every step past the lookahead
        searched = np.concatenate([social, np.zeros((1, *shape), np.uint8)])
    params = config.lattice_params()
    goal = np.asarray(goal_robot, dtype=np.float64)
    goal_cell = np.floor((goal - origin) / resolution_m).astype(np.int64)
    neutral = heuristic_neutral_cost(params, resolution_m)
    heuristic = dijkstra_heuristic(
        cost, goal_cell, neutral, config.lethal_cost, config.allow_unknown
    )
    start = np.asarray(start_pose, dtype=np.float64)
    col, row = ((start[:2] - origin) / resolution_m).astype(np.int64)  # lattice ``_cell``
    inside = start[0] >= origin[0] and start[1] >= origin[1] and col < shape[1] and row < shape[0]
    if not inside or heuristic[row, col] >= POT_HIGH:
        states = np.zeros((0, 6))
        if inside:  # the start state alone, as an A* that never expands would return
            states = np.array([[start[0], start[1], start[2], 0.0, 0.0, 0.0]])
        return TimedPlan(
            states=states,
            timed_path=states[:, [0, 1, 5]].copy(),
            reached_goal=False,
            expansions=0,
            social_layers=social,
            heuristic=heuristic,
            no_route=True,
        )
    fparams, iparams = pack_params(params)
    goal_pose = np.array([goal[0], goal[1], np.nan if goal_yaw_rad is None else goal_yaw_rad])
    states, reached, expansions = lattice_astar(
        cost,
        searched,
        heuristic,
        origin,
        float(resolution_m),
        start,
        goal_pose,
        fparams,
        iparams,
    )
    sample_dt_s = 0.5 * resolution_m / config.max_vel_x_mps
    return TimedPlan(
        states=states,
        timed_path=densify(states, config.time_resolution_s, sample_dt_s),
        reached_goal=bool(reached),
        expansions=int(expansions),
        social_layers=social,
        heuristic=heuristic,
    )


def people_array(people: list[Person]) -> np.ndarray:
    """(P, 4) x, y, vx, vy of detected people (robot frame at t)."""
    rows = [(p.x_m, p.y_m, p.vx_mps, p.vy_mps) for p in people]
    return np.asarray(rows, dtype=np.float64).reshape(-1, 4)


class HumanAwarePlanner:
    """Kollmitz et al.: constant-velocity people, per-time-step social layers, lattice A*."""

    name: ClassVar[str] = "human_aware"
    Config = HumanAwareConfig

    def __init__(self, config: HumanAwareConfig | None = None) -> None:
        self.config = config or HumanAwareConfig()

    def plan(self, scenario: Scenario, *, people: list[Person] | None = None) -> PlanResult:
        """Plan on the scenario's costmap; ``people`` overrides the detector (tests)."""
        t0 = time.perf_counter()
        if people is None:
            people = detect_people(scenario, self.config.people)
        footprint = footprint_for(scenario.robot)
        costmap = build_costmap(scenario, self.config.costmap, footprint)
        result = plan_timed(
            costmap.cost,
            costmap.resolution_m,
            costmap.origin_xy_robot,
            scenario.goal_robot,
            people_array(people),
            self.config,
            inscribed_radius_m=footprint.inscribed_radius_m,
        )
        layers = PlanLayers(
            costmap=costmap,
            people=tuple(people),
            social_layers=result.social_layers,
            timed_path=result.timed_path,
            lattice_states=result.states,
            expansions=result.expansions,
        )
        path = result.timed_path[:, :2].copy()
        if result.reached_goal:
            return PlanResult(path, time.perf_counter() - t0, layers=layers)
        if result.no_route:
            reason = (
                "lattice planner: no route to the goal on the static costmap (the heuristic "
                "wave from the goal never reaches the robot's cell); nothing was searched"
            )
            return PlanResult.failure(reason, time.perf_counter() - t0, layers)
        if path.shape[0] < 2:
            reason = "lattice planner: no edge leaves the start (every first move is blocked)"
            return PlanResult.failure(reason, time.perf_counter() - t0, layers)
        left_m = float(np.linalg.norm(path[-1] - scenario.goal_robot))
        if result.expansions >= self.config.max_expansions:
            why = f"the budget of {self.config.max_expansions} expansions ran out"
        else:
            why = "every reachable state was expanded (the goal is blocked within the lookahead)"
        reason = (
            f"lattice planner: {why} before the goal tolerance; the path is the best state "
            f"found, {left_m:.2f} m from the goal"
        )
        return PlanResult(
            path, time.perf_counter() - t0, status="partial", reason=reason, layers=layers
        )
