"""move_base: costmap_2d + navfn global plan (+ a base_local_planner rollout for playback).

``MoveBasePlanner.plan`` returns navfn's **global plan** from (0, 0) to the goal in the robot
frame at t, as the paper and the public SCAND pipeline use it (the pipeline reads
``/move_base/TrajectoryPlannerROS/global_plan``; scand.md §4.1). When navfn fails (goal cell
lethal or inscribed, or no route; tolerance 0) the result is ``status="failed"`` with a (0, 2)
path and the cause in ``reason``; ``server.eval.evaluate.score_plan`` scores it.

``rollout_local`` simulates the local planner along that plan for closed-loop playback:
``TrajectoryPlannerROS`` (move_base's default, trajectory rollout, planners.md §1.9) or DWA
(§1.8). Simplifications, all deliberate:

- The local costmap is the scenario's costmap frozen at t (no sensor updates while driving);
  the plan is cropped to a ``local_costmap_size_m`` square around the robot as in
  ``transformGlobalPlan``, and the local goal is the last plan point inside it.
- The base follows each command exactly for one control period (no slip, no latency).
- Diff-drive sampling only (no ``holonomic_robot`` strafing, no ``y`` samples).
- One step count per sampling round (the largest any sample needs), not one per sample.
- TrajectoryPlanner's escape (backing up at ``escape_vel``), DWA's oscillation critic, its
  speed-dependent footprint scaling and the shifted-plan detail of the goal-front critic are
  left out; when no sample is valid the robot stops and the rollout ends there.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass
from typing import ClassVar, Literal

import numpy as np
from numba import njit

from server.data.scenarios import Scenario
from server.planners.base import PlanLayers, PlanResult
from server.planners.costmap import (
    Costmap,
    CostmapConfig,
    Footprint,
    build_costmap,
    footprint_for,
)
from server.planners.navfn import navfn_costs, no_plan_reason, plan_with_potential


@dataclass(frozen=True)
class MoveBaseConfig(CostmapConfig):
    """move_base parameters: the costmap fields (inherited) plus navfn and the local planner.

    Local-planner defaults are the effective ``.cfg`` values: BaseLocalPlanner.cfg for
    ``"trajectory"`` (§1.9) and DWAPlanner.cfg (noetic) for ``"dwa"`` (§1.8).
    """

    footprint_padding_jackal_m: float = 0.1  # m, jackal_navigation footprint_padding
    footprint_padding_spot_m: float = 0.01  # m, costmap_2d default (no Spot config known)
    # navfn (NavfnROS; allow_unknown true, default_tolerance 0.0 - only 0 is implemented)
    neutral_cost: int = 50  # COST_NEUTRAL
    cost_factor: float = 0.8  # COST_FACTOR
    allow_unknown: bool = True
    # Local planner (used only by rollout_local)
    local_planner: Literal["trajectory", "dwa"] = "trajectory"  # move_base default
    controller_frequency_hz: float = 20.0  # move_base controller_frequency
    rollout_s: float = 5.0  # s simulated by rollout_local
    local_costmap_size_m: float = 10.0  # m, jackal local costmap 10 x 10 rolling
    max_vel_x_mps: float = 0.55
    min_vel_x_mps: float = 0.0
    max_vel_theta_radps: float = 1.0
    min_in_place_vel_theta_radps: float = 0.4  # TrajectoryPlanner
    acc_lim_x_mps2: float = 2.5
    acc_lim_theta_radps2: float = 3.2
    sim_time_s: float = 1.7
    sim_granularity_m: float = 0.025
    angular_sim_granularity_rad: float = 0.025  # TrajectoryPlanner (DWA: dwa_ value below)
    vx_samples: int = 20  # TrajectoryPlanner (DWA: 3)
    vtheta_samples: int = 20
    path_distance_bias: float = 0.6  # TrajectoryPlanner: x cells; DWA noetic: x res x cells
    goal_distance_bias: float = 0.8
    occdist_scale: float = 0.01
    xy_goal_tolerance_m: float = 0.10
    dwa_vx_samples: int = 3
    dwa_vth_samples: int = 20
    dwa_angular_sim_granularity_rad: float = 0.1
    dwa_min_vel_trans_mps: float = 0.1
    dwa_min_vel_theta_radps: float = 0.4
    dwa_forward_point_distance_m: float = 0.325

    def __post_init__(self) -> None:
        super().__post_init__()
        if self.local_planner not in ("trajectory", "dwa"):
            msg = f"local_planner must be 'trajectory' or 'dwa' (got {self.local_planner!r})"
            raise ValueError(msg)

    def footprint(self, robot: str) -> Footprint:
        pad = self.footprint_padding_spot_m if robot == "spot" else self.footprint_padding_jackal_m
        return footprint_for(robot, pad)


class MoveBasePlanner:
    """move_base's navfn global plan on a costmap_2d built from the scenario's LiDAR."""

    name: ClassVar[str] = "move_base"
    Config = MoveBaseConfig

    def __init__(self, config: MoveBaseConfig | None = None) -> None:
        self.config = config or MoveBaseConfig()

    def plan(self, scenario: Scenario) -> PlanResult:
        t0 = time.perf_counter()
        cfg = self.config
        costmap = build_costmap(scenario, cfg.costmap_config(), cfg.footprint(scenario.robot))

        def costs_fn(c: np.ndarray) -> np.ndarray:
            return navfn_costs(
                c, neutral=cfg.neutral_cost, factor=cfg.cost_factor, allow_unknown=cfg.allow_unknown
            )

        out = plan_with_potential(costmap, scenario.goal_robot, costs_fn=costs_fn)
        if out is None:
            reason = "navfn: " + no_plan_reason(costmap, scenario.goal_robot, costs_fn=costs_fn)
            return PlanResult.failure(reason, time.perf_counter() - t0, PlanLayers(costmap=costmap))
        path, pot = out
        layers = PlanLayers(costmap=costmap, potential=pot)
        return PlanResult(path, time.perf_counter() - t0, layers=layers)


@njit(cache=True)
def _bfs(blocked, seeds_r, seeds_c):
    """MapGrid distances in cells (4-connected BFS); blocked cells are never entered."""
    h, w = blocked.shape
    unreachable = h * w + 1
    dist = np.full((h, w), unreachable, dtype=np.int64)
    qr = np.empty(h * w + seeds_r.shape[0], dtype=np.int64)
    qc = np.empty(h * w + seeds_r.shape[0], dtype=np.int64)
    tail = 0
    for i in range(seeds_r.shape[0]):
        r, c = seeds_r[i], seeds_c[i]
        if dist[r, c] != 0:
            dist[r, c] = 0
            qr[tail] = r
            qc[tail] = c
            tail += 1
    head = 0
    while head < tail:
        r, c = qr[head], qc[head]
        head += 1
        d = dist[r, c] + 1
        for dr, dc in ((1, 0), (-1, 0), (0, 1), (0, -1)):
            rr, cc = r + dr, c + dc
            if 0 <= rr < h and 0 <= cc < w and not blocked[rr, cc] and dist[rr, cc] > d:
                dist[rr, cc] = d
                qr[tail] = rr
                qc[tail] = cc
                tail += 1
    return dist


def _densify(path: np.ndarray, step_m: float) -> np.ndarray:
    """Polyline resampled so consecutive points are <= step_m apart (adjustPlanResolution)."""
    if path.shape[0] < 2:
        return path
    seg = np.linalg.norm(np.diff(path, axis=0), axis=1)
    s = np.concatenate([[0.0], np.cumsum(seg)])
    q = np.linspace(0.0, s[-1], max(int(math.ceil(s[-1] / step_m)), 1) + 1)
    return np.column_stack([np.interp(q, s, path[:, 0]), np.interp(q, s, path[:, 1])])


def _outline(fp: Footprint, step_m: float) -> np.ndarray:
    """(F, 2) points along the padded footprint's edges (the rasterised outline)."""
    v = fp.padded_m
    pts = []
    for i in range(len(v)):
        a, b = v[i], v[(i + 1) % len(v)]
        n = max(int(math.ceil(np.linalg.norm(b - a) / step_m)), 1)
        pts.append(a + np.linspace(0.0, 1.0, n, endpoint=False)[:, None] * (b - a))
    return np.vstack(pts)


def _samples(cfg: MoveBaseConfig, v: float, w: float, goal_dist_m: float) -> np.ndarray:
    """(S, 2) (vx, omega) samples of TrajectoryPlanner or DWA."""
    if cfg.local_planner == "dwa":
        sp = 1.0 / cfg.controller_frequency_hz
        lo_v = max(cfg.min_vel_x_mps, v - cfg.acc_lim_x_mps2 * sp)
        hi_v = min(cfg.max_vel_x_mps, v + cfg.acc_lim_x_mps2 * sp)
        lo_w = max(-cfg.max_vel_theta_radps, w - cfg.acc_lim_theta_radps2 * sp)
        hi_w = min(cfg.max_vel_theta_radps, w + cfg.acc_lim_theta_radps2 * sp)
        vs = _velocity_iterator(lo_v, hi_v, cfg.dwa_vx_samples)
        ws = _velocity_iterator(lo_w, hi_w, cfg.dwa_vth_samples)
        s = np.array([(a, b) for a in vs for b in ws])
        ok = ~(
            (np.abs(s[:, 0]) < cfg.dwa_min_vel_trans_mps)
            & (np.abs(s[:, 1]) < cfg.dwa_min_vel_theta_radps)
        )
        ok &= np.abs(s[:, 0]) <= cfg.max_vel_x_mps
        return s[ok]
    st = cfg.sim_time_s
    hi_v = min(cfg.max_vel_x_mps, goal_dist_m / st)
    hi_v = max(min(hi_v, v + cfg.acc_lim_x_mps2 * st), cfg.min_vel_x_mps)
    lo_v = max(cfg.min_vel_x_mps, v - cfg.acc_lim_x_mps2 * st)
    hi_w = min(cfg.max_vel_theta_radps, w + cfg.acc_lim_theta_radps2 * st)
    lo_w = max(-cfg.max_vel_theta_radps, w - cfg.acc_lim_theta_radps2 * st)
    vs = np.linspace(lo_v, hi_v, cfg.vx_samples)
    ws = np.concatenate([[0.0], np.linspace(lo_w, hi_w, cfg.vtheta_samples)])
    fwd = np.array([(a, b) for a in vs for b in ws])
    # In-place rotations, bumped up to min_in_place_vel_theta.
    rot = np.linspace(lo_w, hi_w, cfg.vtheta_samples)
    mag = np.maximum(np.abs(rot), cfg.min_in_place_vel_theta_radps)
    rot = np.where(rot < 0, -mag, mag)
    return np.vstack([fwd, np.column_stack([np.zeros_like(rot), rot])])


def _velocity_iterator(lo: float, hi: float, n: int) -> np.ndarray:
    """base_local_planner VelocityIterator: n samples incl. both ends, + 0 if straddled."""
    if hi <= lo or n < 2:
        return np.array([lo])
    vals = np.linspace(lo, hi, max(n, 2))
    if lo < 0.0 < hi:
        vals = np.sort(np.concatenate([vals, [0.0]]))
    return vals


def _simulate(
    cfg: MoveBaseConfig, pose: np.ndarray, v: float, w: float, samples: np.ndarray
) -> np.ndarray:
    """(S, T+1, 3) trajectories over sim_time (TrajectoryPlanner ramps with acc limits)."""
    st = cfg.sim_time_s
    ang = (
        cfg.dwa_angular_sim_granularity_rad
        if cfg.local_planner == "dwa"
        else (cfg.angular_sim_granularity_rad)
    )
    need = np.maximum(
        np.abs(samples[:, 0]) * st / cfg.sim_granularity_m, np.abs(samples[:, 1]) * st / ang
    )
    n = max(int(math.ceil(need.max())) if samples.size else 1, 1)
    dt = st / n
    s_n = samples.shape[0]
    x = np.full(s_n, pose[0])
    y = np.full(s_n, pose[1])
    th = np.full(s_n, pose[2])
    vx = np.full(s_n, v)
    vw = np.full(s_n, w)
    out = np.empty((s_n, n + 1, 3))
    out[:, 0] = pose
    for k in range(n):
        if cfg.local_planner == "dwa":
            vx, vw = samples[:, 0], samples[:, 1]
        else:
            vx = vx + np.clip(samples[:, 0] - vx, -cfg.acc_lim_x_mps2 * dt, cfg.acc_lim_x_mps2 * dt)
            vw = vw + np.clip(
                samples[:, 1] - vw, -cfg.acc_lim_theta_radps2 * dt, cfg.acc_lim_theta_radps2 * dt
            )
        x = x + vx * np.cos(th) * dt
        y = y + vx * np.sin(th) * dt
        th = th + vw * dt
        out[:, k + 1, 0], out[:, k + 1, 1], out[:, k + 1, 2] = x, y, th
    return out


@njit(cache=True)
def _trajectory_costs(trajs, outline, cost, path_dist, goal_dist, ox, oy, res):
    """Per trajectory: rejected?, max footprint/centre cost, MapGrid distances at the end.

    Rejected when any point's footprint outline or centre cell is lethal, unknown or off the
    map, or its path / goal distance is unreachable (stop_on_failure).
    """
    s_n, t_n = trajs.shape[0], trajs.shape[1]
    h, w = cost.shape
    unreachable = h * w + 1
    bad = np.zeros(s_n, dtype=np.bool_)
    occ = np.zeros(s_n)
    pd_end = np.zeros(s_n)
    gd_end = np.zeros(s_n)
    for i in range(s_n):
        worst = 0
        for k in range(t_n):
            x, y, th = trajs[i, k, 0], trajs[i, k, 1], trajs[i, k, 2]
            c = int(np.floor((x - ox) / res + 1e-9))
            r = int(np.floor((y - oy) / res + 1e-9))
            if c < 0 or c >= w or r < 0 or r >= h or cost[r, c] >= 254:
                bad[i] = True
                break
            if path_dist[r, c] >= unreachable or goal_dist[r, c] >= unreachable:
                bad[i] = True
                break
            worst = max(worst, int(cost[r, c]))
            ct, sn = np.cos(th), np.sin(th)
            for f in range(outline.shape[0]):
                fx = x + ct * outline[f, 0] - sn * outline[f, 1]
                fy = y + sn * outline[f, 0] + ct * outline[f, 1]
                fc = int(np.floor((fx - ox) / res + 1e-9))
                fr = int(np.floor((fy - oy) / res + 1e-9))
                if fc < 0 or fc >= w or fr < 0 or fr >= h or cost[fr, fc] >= 254:
                    bad[i] = True
                    break
                worst = max(worst, int(cost[fr, fc]))
            if bad[i]:
                break
            pd_end[i] = path_dist[r, c]
            gd_end[i] = goal_dist[r, c]
        occ[i] = worst
    return bad, occ, pd_end, gd_end


def _score(
    cfg: MoveBaseConfig,
    costmap: Costmap,
    trajs: np.ndarray,
    outline: np.ndarray,
    path_dist: np.ndarray,
    goal_dist: np.ndarray,
    final_goal: np.ndarray,
) -> np.ndarray:
    """(S,) trajectory costs; < 0 = rejected."""
    cost = costmap.cost
    h, w = cost.shape
    res = costmap.resolution_m
    o = np.asarray(costmap.origin_xy_robot)
    unreachable = h * w + 1

    def lookup(xy: np.ndarray, grid: np.ndarray, off: int) -> tuple[np.ndarray, np.ndarray]:
        c = np.floor((xy - o) / res + 1e-9).astype(np.int64)
        inside = (c[..., 0] >= 0) & (c[..., 0] < w) & (c[..., 1] >= 0) & (c[..., 1] < h)
        cc = np.where(inside[..., None], c, 0)
        return np.where(inside, grid[cc[..., 1], cc[..., 0]], off), inside

    xy = trajs[..., :2]
    th = trajs[..., 2]
    bad, occ, pd_end, gd_end = _trajectory_costs(
        np.ascontiguousarray(trajs), outline, cost, path_dist, goal_dist, o[0], o[1], res
    )
    if cfg.local_planner == "dwa":
        nose = xy[:, -1] + cfg.dwa_forward_point_distance_m * np.column_stack(
            [np.cos(th[:, -1]), np.sin(th[:, -1])]
        )
        ad, _ = lookup(nose, path_dist, unreachable)
        gfd, _ = lookup(nose, goal_dist, unreachable)
        near_goal = np.linalg.norm(xy[0, 0] - final_goal) <= cfg.dwa_forward_point_distance_m
        p_s, g_s = res * cfg.path_distance_bias, res * cfg.goal_distance_bias
        a_s = 0.0 if near_goal else p_s
        total = p_s * pd_end + a_s * ad + g_s * gd_end + g_s * gfd + cfg.occdist_scale * occ
    else:
        total = (
            cfg.path_distance_bias * pd_end
            + cfg.goal_distance_bias * gd_end
            + cfg.occdist_scale * occ
        )
    return np.where(bad, -1.0, total)


def rollout_local(
    costmap: Costmap,
    global_path: np.ndarray,
    config: MoveBaseConfig,
    *,
    robot: str = "jackal",
    start_pose: tuple[float, float, float] = (0.0, 0.0, 0.0),
) -> np.ndarray:
    """(K, 3) x, y, yaw (robot frame at t) of the local planner driving along ``global_path``.

    Starts at rest at ``start_pose``; one row per control period (1 / controller_frequency)
    for ``rollout_s`` seconds, fewer when the goal (within ``xy_goal_tolerance_m``) is reached
    or no sampled trajectory is valid. See the module docstring for the simplifications.
    """
    cfg = config
    path = np.asarray(global_path, dtype=np.float64)
    pose = np.asarray(start_pose, dtype=np.float64)
    out = [pose.copy()]
    if path.shape[0] == 0:
        return np.asarray(out)
    res = costmap.resolution_m
    blocked = costmap.cost >= 253
    outline = _outline(cfg.footprint(robot), res)
    dense = _densify(path, res)
    final_goal = path[-1]
    v = w = 0.0
    period = 1.0 / cfg.controller_frequency_hz
    half = cfg.local_costmap_size_m / 2.0
    for _ in range(int(round(cfg.rollout_s * cfg.controller_frequency_hz))):
        dist_goal = float(np.linalg.norm(final_goal - pose[:2]))
        if dist_goal <= cfg.xy_goal_tolerance_m:
            break
        plan = dense
        if cfg.local_planner == "trajectory":  # prune_plan: drop what lies > 1 m behind
            near = np.nonzero(np.linalg.norm(plan - pose[:2], axis=1) < 1.0)[0]
            if near.size:
                plan = plan[near[0] :]
        inside = (np.abs(plan - pose[:2]) <= half).all(axis=1)
        first_out = np.nonzero(~inside)[0]
        local = plan[: first_out[0]] if first_out.size and first_out[0] > 0 else plan[inside]
        if local.shape[0] == 0:
            break
        cells = costmap.world_to_cell(local)
        cells = cells[costmap.contains(cells)]
        if cells.shape[0] == 0:
            break
        path_dist = _bfs(blocked, cells[:, 1].copy(), cells[:, 0].copy())
        goal_dist = _bfs(blocked, cells[-1:, 1].copy(), cells[-1:, 0].copy())
        samples = _samples(cfg, v, w, dist_goal)
        if samples.shape[0] == 0:
            break
        trajs = _simulate(cfg, pose, v, w, samples)
        scores = _score(cfg, costmap, trajs, outline, path_dist, goal_dist, final_goal)
        valid = scores >= 0
        if not valid.any():
            break
        best = int(np.argmin(np.where(valid, scores, np.inf)))
        v, w = float(samples[best, 0]), float(samples[best, 1])
        n_sub = 5
        for _k in range(n_sub):
            pose = pose + np.array([v * math.cos(pose[2]), v * math.sin(pose[2]), w]) * (
                period / n_sub
            )
        out.append(pose.copy())
    return np.asarray(out)
