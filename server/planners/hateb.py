"""HATEB: a timed elastic band for the robot, optimised jointly with one band per nearby human.

Re-implements the optimisation of ``sphanit/CoHAN_Planner : hateb_local_planner`` (TEB with
human elastic bands, planners.md §4.3-§4.5) for offline rollouts. Each band is a sequence of
poses (x, y, theta) with a time difference dt between consecutive poses; start and end poses are
fixed, the rest are optimised to minimise ``sum w * e^2`` over the TEB edges (velocity and
acceleration bounds, non-holonomic kinematics, time-optimality, obstacles, via-points) and the
HATEB human-robot edges (safety distance, time to collision, relative velocity, visibility),
which link robot pose i to human pose i up to the shorter band.

Mode: HumanAware (planning_mode 1) with the cfg default ``use_external_prediction`` False,
i.e. the VelObs branch of §4.4: human bands are initialised from a constant-velocity
prediction over 5 s and still optimised.

Deviations from the C++ (all deliberate, for an offline, deterministic re-implementation):
- Optimiser: ``scipy.optimize.least_squares`` (trust-region reflective with the sparse LSMR
  subproblem solver, a forward-difference Jacobian over the bands' sparsity pattern) instead
  of g2o's sparse Levenberg-Marquardt; each outer iteration runs to convergence or
  ``max_nfev_per_outer`` evaluations (g2o: ``no_inner_iterations`` 5 LM steps). dt is bounded
  below by ``min_dt_s`` (g2o leaves it unbounded). Sparse on purpose: dense solvers hit
  multithreaded BLAS, which is slow on a loaded machine.
- Obstacles: each pose is penalised on its distance to the nearest lethal (254) costmap cell
  (a Euclidean distance field, bilinearly interpolated) instead of TEB's per-obstacle
  association (force-inclusion/cut-off factors); the robot is TEB's default point footprint.
- Velocity sign uses TEB's smooth ``fast_sigmoid(100 * ds . heading)``.
- Humans: the nominal-speed edge uses the current speed (no 5-sample moving average), human
  bands keep the robot's non-holonomic edge (so heading follows motion, needed for the
  visibility edge) and an obstacle edge at ``human_radius_m``; a human band's end velocity is
  free (the robot's is zero: ``free_goal_vel`` False). No homotopy-class planning, no dynamic
  obstacle edges, no Backoff/Approach modes.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
from scipy import ndimage, sparse
from scipy.optimize import least_squares

from server.planners.costmap import Costmap, distance_to_zero_cells

LETHAL = 254


@dataclass(frozen=True)
class HatebConfig:
    """HATEB parameters: HATebLocalPlannerReconfigure.cfg defaults (planners.md §4.5)."""

    # Trajectory
    dt_ref_s: float = 0.3  # s, desired temporal resolution
    dt_hysteresis_s: float = 0.1  # s, autoResize hysteresis
    min_samples: int = 3  # poses, robot and human bands
    max_samples: int = 500  # poses (TEB default)
    teb_autosize: bool = True
    max_global_plan_lookahead_dist_m: float = 3.0  # m of global plan in the local band
    teb_init_skip_dist_m: float = 0.4  # m between plan poses used to initialise the band
    global_plan_viapoint_sep_m: float = -0.1  # m; negative: no via-points (cfg default)
    # Robot (diff-drive, max_vel_y 0)
    max_vel_x_mps: float = 0.4
    max_vel_x_backwards_mps: float = 0.2
    max_vel_theta_radps: float = 0.3
    acc_lim_x_mps2: float = 0.5
    acc_lim_theta_radps2: float = 0.5
    robot_radius_m: float = 0.0  # TEB point footprint model: circumscribed radius 0 (for TTC)
    # Human
    human_radius_m: float = 0.2  # hateb_config.h (not in cfg)
    max_human_vel_x_mps: float = 0.4
    max_human_vel_x_backwards_mps: float = 0.001
    max_human_vel_theta_radps: float = 0.3
    human_acc_lim_x_mps2: float = 0.6
    human_acc_lim_theta_radps2: float = 0.8
    min_nominal_human_vel_mps: float = 0.3  # nominal = max(0.3, speed) (use_human_elastic_vel)
    fov_deg: float = 90.0
    # Obstacles
    min_obstacle_dist_m: float = 0.5
    inflation_dist_m: float = 0.6
    # Optimisation
    no_outer_iterations: int = 4
    max_nfev_per_outer: int = 30  # replaces no_inner_iterations 5 (g2o LM steps), see module doc
    min_dt_s: float = 0.01  # s, lower bound on every dt
    penalty_epsilon: float = 0.1
    weight_max_vel_x: float = 2.0
    weight_max_vel_theta: float = 1.0
    weight_acc_lim_x: float = 1.0
    weight_acc_lim_theta: float = 1.0
    weight_kinematics_nh: float = 1000.0
    weight_kinematics_forward_drive: float = 1.0
    weight_optimaltime: float = 1.0
    weight_obstacle: float = 50.0
    weight_inflation: float = 0.1
    weight_viapoint: float = 1.0
    weight_adapt_factor: float = 2.0  # obstacle weight x this per outer iteration
    weight_human_optimaltime: float = 1.0
    weight_human_viapoint: float = 1.0
    weight_max_human_vel_x: float = 2.0  # cfg 0 clamped to min 2 (§4.5)
    weight_nominal_human_vel_x: float = 2.0
    weight_max_human_vel_theta: float = 2.0
    weight_human_acc_lim_x: float = 2.0
    weight_human_acc_lim_theta: float = 2.0
    weight_human_robot_safety: float = 20.0
    weight_human_robot_ttc: float = 20.0
    weight_human_robot_rel_vel: float = 20.0
    weight_human_robot_visibility: float = 20.0
    # Hateb
    use_human_robot_safety_c: bool = False  # cfg default (header and CoHAN_Navigation: True)
    human_robot_safety_active_dist_m: float = 2.0  # safety edges only if nearest human closer
    use_human_robot_ttc_c: bool = True
    scale_human_robot_ttc_c: bool = True
    human_robot_ttc_scale_alpha: float = 1.0
    use_human_robot_rel_vel_c: bool = True
    use_human_robot_visi_c: bool = True
    min_human_robot_dist_m: float = 0.6
    ttc_threshold_s: float = 5.0
    rel_vel_cost_threshold: float = 5.0
    visibility_cost_threshold: float = 5.0
    # Human selection and prediction (hateb_local_planner_ros humansCB, predictHumansVelObs)
    max_human_dist_m: float = 10.0  # m, humans considered
    max_humans: int = 2  # nearest visible moving humans that get bands
    visibility_samples: int = 500  # samples on the robot-human segment (100 with >= 5 humans)
    prediction_horizon_s: float = 5.0  # s, 10 constant-velocity steps of 0.5 s

    def __post_init__(self) -> None:
        if not self.dt_ref_s > self.dt_hysteresis_s >= 0:
            msg = "need dt_ref_s > dt_hysteresis_s >= 0"
            raise ValueError(msg)
        if self.no_outer_iterations < 0 or self.max_nfev_per_outer < 1:
            msg = "need no_outer_iterations >= 0 and max_nfev_per_outer >= 1"
            raise ValueError(msg)


@dataclass(frozen=True)
class HatebBands:
    """Optimised bands: each (N, 4) x_m, y_m, theta_rad, dt_s (dt to the next pose; last 0)."""

    robot: np.ndarray
    humans: tuple[np.ndarray, ...]
    cost: float  # 0.5 * sum(w e^2) after the last outer iteration
    nfev: int  # residual evaluations, all outer iterations


# ---------------------------------------------------------------------------------------------
# Penalties (teb_local_planner penalties.h), vectorised


def _bound_interval(x: np.ndarray, lo: float, hi: float, eps: float) -> np.ndarray:
    return np.maximum(lo + eps - x, 0.0) + np.maximum(x - (hi - eps), 0.0)


def _bound_below(x: np.ndarray, a: float, eps: float) -> np.ndarray:
    return np.maximum(a + eps - x, 0.0)


def _wrap(angle: np.ndarray) -> np.ndarray:
    return (angle + np.pi) % (2.0 * np.pi) - np.pi


# ---------------------------------------------------------------------------------------------
# Band initialisation and resizing


def plan_prefix(path_robot: np.ndarray, length_m: float) -> np.ndarray:
    """(K, 2) the first ``length_m`` of a polyline (cut by interpolation at that length)."""
    p = np.asarray(path_robot, dtype=np.float64)
    if p.shape[0] < 2:
        return p.copy()
    s = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(p, axis=0), axis=1))])
    if s[-1] <= length_m:
        return p.copy()
    k = int(np.searchsorted(s, length_m))
    f = (length_m - s[k - 1]) / max(s[k] - s[k - 1], 1e-12)
    return np.vstack([p[:k], p[k - 1] + f * (p[k] - p[k - 1])])


def init_robot_band(path_robot: np.ndarray, config: HatebConfig) -> tuple[np.ndarray, np.ndarray]:
    """Poses (N, 3) and dts (N-1,) on the plan prefix (TEB initTrajectoryToGoal).

    Plan poses at least ``teb_init_skip_dist_m`` apart, headings along the plan
    (global_plan_overwrite_orientation) except the start (the robot's heading, 0), and
    dt = max(distance / max_vel_x, |dtheta| / max_vel_theta) (estimateDeltaT).
    """
    prefix = plan_prefix(path_robot, config.max_global_plan_lookahead_dist_m)
    s = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(prefix, axis=0), axis=1))])
    n_seg = max(int(np.ceil(s[-1] / config.teb_init_skip_dist_m)), 1)
    si = np.linspace(0.0, s[-1], n_seg + 1)
    xy = np.column_stack([np.interp(si, s, prefix[:, 0]), np.interp(si, s, prefix[:, 1])])
    d = np.diff(xy, axis=0)
    theta = np.concatenate([[0.0], np.arctan2(d[:, 1], d[:, 0])])
    poses = np.column_stack([xy, theta])
    dt = _estimate_dt(poses, config.max_vel_x_mps, config.max_vel_theta_radps)
    return poses, dt


def init_human_band(
    xyv: np.ndarray, config: HatebConfig, step_s: float = 0.5
) -> tuple[np.ndarray, np.ndarray]:
    """Poses and dts of a constant-velocity prediction (VelObs: 0.5 s steps over the horizon)."""
    x, y, vx, vy = (float(v) for v in xyv)
    t = np.arange(0.0, config.prediction_horizon_s + 1e-9, step_s)
    theta = np.full(t.shape, np.arctan2(vy, vx))
    poses = np.column_stack([x + vx * t, y + vy * t, theta])
    return poses, np.full(t.shape[0] - 1, step_s)


def _estimate_dt(poses: np.ndarray, max_vel: float, max_omega: float) -> np.ndarray:
    d = np.linalg.norm(np.diff(poses[:, :2], axis=0), axis=1)
    dth = np.abs(_wrap(np.diff(poses[:, 2])))
    return np.maximum(np.maximum(d / max_vel, dth / max_omega), 1e-3)


def auto_resize(
    poses: np.ndarray, dt: np.ndarray, config: HatebConfig
) -> tuple[np.ndarray, np.ndarray]:
    """TEB autoResize: split intervals above dt_ref + hysteresis, merge those below dt_ref - hyst.

    Runs over the band until nothing changes (at most 100 passes, TEB's non-fast mode).
    """
    p, t = list(poses), list(dt)
    hi, lo = config.dt_ref_s + config.dt_hysteresis_s, config.dt_ref_s - config.dt_hysteresis_s
    for _ in range(100):
        changed, i = False, 0
        while i < len(t):  # bands hold tens of poses: a plain loop is cheap here
            if t[i] > hi and len(p) < config.max_samples:
                mid = p[i].copy()
                mid[:2] = 0.5 * (p[i][:2] + p[i + 1][:2])
                mid[2] = p[i][2] + 0.5 * _wrap(np.asarray(p[i + 1][2] - p[i][2]))
                p.insert(i + 1, mid)
                t[i] *= 0.5
                t.insert(i + 1, t[i])
                changed = True
                i += 2
            elif t[i] < lo and len(p) > config.min_samples:
                if i < len(t) - 1:
                    t[i + 1] += t[i]
                    del t[i]
                    del p[i + 1]
                else:  # last interval: merge backwards
                    if i == 0:
                        break
                    t[i - 1] += t[i]
                    del t[i]
                    del p[i]
                changed = True
            else:
                i += 1
        if not changed:
            break
    return np.array(p), np.array(t)


# ---------------------------------------------------------------------------------------------
# Obstacle distance field


@dataclass(frozen=True)
class DistanceField:
    """Euclidean distance (m) from each cell centre to the nearest lethal cell centre."""

    dist_m: np.ndarray | None  # (H, W); None: no lethal cell
    resolution_m: float
    origin_xy_robot: tuple[float, float]

    @classmethod
    def from_costmap(cls, costmap: Costmap | None) -> DistanceField:
        if costmap is None or not (costmap.cost == LETHAL).any():
            res = 0.05 if costmap is None else costmap.resolution_m
            origin = (0.0, 0.0) if costmap is None else costmap.origin_xy_robot
            return cls(None, res, origin)
        dist = distance_to_zero_cells(costmap.cost != LETHAL) * costmap.resolution_m
        return cls(dist, costmap.resolution_m, costmap.origin_xy_robot)

    def at(self, xy_robot: np.ndarray) -> np.ndarray:
        """Bilinearly interpolated distance at (N, 2) points; inf without obstacles."""
        xy = np.asarray(xy_robot, dtype=np.float64).reshape(-1, 2)
        if self.dist_m is None:
            return np.full(xy.shape[0], np.inf)
        col = (xy[:, 0] - self.origin_xy_robot[0]) / self.resolution_m - 0.5
        row = (xy[:, 1] - self.origin_xy_robot[1]) / self.resolution_m - 0.5
        return ndimage.map_coordinates(self.dist_m, [row, col], order=1, mode="nearest")

    def blocked(self, a_xy: np.ndarray, b_xy: np.ndarray, samples: int) -> bool:
        """Whether the straight segment a -> b crosses a lethal cell (HATEB visibility check)."""
        if self.dist_m is None:
            return False
        f = np.linspace(0.0, 1.0, samples)[:, None]
        pts = np.asarray(a_xy)[None, :] * (1.0 - f) + np.asarray(b_xy)[None, :] * f
        h, w = self.dist_m.shape
        col = np.floor((pts[:, 0] - self.origin_xy_robot[0]) / self.resolution_m).astype(int)
        row = np.floor((pts[:, 1] - self.origin_xy_robot[1]) / self.resolution_m).astype(int)
        inside = (col >= 0) & (col < w) & (row >= 0) & (row < h)
        return bool((self.dist_m[row[inside], col[inside]] == 0.0).any())


def select_humans(
    humans_xyv: np.ndarray, field: DistanceField, config: HatebConfig, static_speed_mps: float
) -> np.ndarray:
    """Indices of the humans that get bands: in front, < max_human_dist_m, visible, moving,
    the ``max_humans`` nearest (hateb_local_planner_ros humansCB)."""
    h = np.asarray(humans_xyv, dtype=np.float64).reshape(-1, 4)
    dist = np.hypot(h[:, 0], h[:, 1])
    moving = np.abs(h[:, 2:4]).sum(axis=1) >= static_speed_mps
    candidates = np.flatnonzero((dist < config.max_human_dist_m) & (h[:, 0] >= 0.0) & moving)
    samples = config.visibility_samples if h.shape[0] < 5 else 100
    visible = [i for i in candidates if not field.blocked(np.zeros(2), h[i, :2], samples)]
    order = sorted(visible, key=lambda i: (dist[i], i))
    return np.array(order[: config.max_humans], dtype=np.int64)


# ---------------------------------------------------------------------------------------------
# The least-squares problem


@dataclass(frozen=True)
class _Band:
    poses: np.ndarray  # (N, 3) with the fixed start and end
    dt: np.ndarray  # (N-1,)
    pose_idx: np.ndarray  # (N, 3) variable index, -1 for the fixed start/end poses
    dt_idx: np.ndarray  # (N-1,)


def _layout(bands: list[tuple[np.ndarray, np.ndarray]]) -> tuple[list[_Band], np.ndarray]:
    out, chunks, k = [], [], 0
    for poses, dt in bands:
        n = poses.shape[0]
        pose_idx = np.full((n, 3), -1, dtype=np.int64)
        pose_idx[1:-1] = np.arange(k, k + 3 * (n - 2)).reshape(-1, 3)
        k += 3 * (n - 2)
        dt_idx = np.arange(k, k + n - 1)
        k += n - 1
        out.append(_Band(poses.copy(), dt.copy(), pose_idx, dt_idx))
        chunks += [poses[1:-1].ravel(), dt]
    return out, np.concatenate(chunks)


def _unpack(z: np.ndarray, band: _Band) -> tuple[np.ndarray, np.ndarray]:
    poses = band.poses.copy()
    free = band.pose_idx[1:-1, 0]
    if free.size:
        poses[1:-1] = z[free[0] : free[0] + 3 * free.size].reshape(-1, 3)
    return poses, z[band.dt_idx]


def _kinematics(poses: np.ndarray, dt: np.ndarray) -> dict[str, np.ndarray]:
    d = np.diff(poses[:, :2], axis=0)
    dist = np.linalg.norm(d, axis=1)
    c, s = np.cos(poses[:, 2]), np.sin(poses[:, 2])
    ahead = d[:, 0] * c[:-1] + d[:, 1] * s[:-1]
    sig = 100.0 * ahead
    v = sig / (1.0 + np.abs(sig)) * dist / dt  # TEB fast_sigmoid sign
    omega = _wrap(np.diff(poses[:, 2])) / dt
    nh = np.abs((c[:-1] + c[1:]) * d[:, 1] - (s[:-1] + s[1:]) * d[:, 0])
    return {"v": v, "omega": omega, "vel_xy": d / dt[:, None], "nh": nh, "ahead": ahead}


def _accel(x: np.ndarray, dt: np.ndarray, x_start: float, x_goal: float | None) -> np.ndarray:
    mid = (x[1:] - x[:-1]) * 2.0 / (dt[:-1] + dt[1:])
    parts = [[(x[0] - x_start) / dt[0]], mid]
    if x_goal is not None:
        parts.append([(x_goal - x[-1]) / dt[-1]])
    return np.concatenate(parts)


def _band_deps(band: _Band, *, with_goal_acc: bool) -> dict[str, np.ndarray]:
    """Variable indices each band residual depends on (rows padded with -1)."""
    n = band.poses.shape[0]
    seg = np.arange(n - 1)
    p, t = band.pose_idx, band.dt_idx
    vel = np.column_stack([p[seg], p[seg + 1], t[seg]])
    k = np.arange(n - 2)
    acc_mid = np.column_stack([p[k], p[k + 1], p[k + 2], t[k], t[k + 1]])
    pad = acc_mid.shape[1] if acc_mid.size else 11
    acc = [np.pad(vel[:1], ((0, 0), (0, pad - vel.shape[1])), constant_values=-1), acc_mid]
    if with_goal_acc:
        acc.append(np.pad(vel[-1:], ((0, 0), (0, pad - vel.shape[1])), constant_values=-1))
    return {
        "vel": vel,
        "acc": np.vstack([a.reshape(-1, pad) for a in acc]),
        "kin": np.column_stack([p[seg], p[seg + 1]]),
        "time": t[:, None],
        "pose": p[1:-1, :2],
    }


class _Problem:
    """Residuals of one outer iteration (fixed graph: band sizes, via-point associations)."""

    def __init__(
        self,
        bands: list[_Band],
        human_xyv: np.ndarray,
        robot_vel: tuple[float, float],
        field: DistanceField,
        config: HatebConfig,
        obstacle_scale: float,
        viapoints: np.ndarray,
    ) -> None:
        self.bands, self.human_xyv, self.robot_vel = bands, human_xyv, robot_vel
        self.field, self.cfg, self.obstacle_scale = field, config, obstacle_scale
        robot = bands[0]
        # Via-points attach to the nearest free robot pose (TEB AddEdgesViaPoints).
        if viapoints.shape[0] and robot.poses.shape[0] > 2:
            d = np.linalg.norm(robot.poses[None, 1:-1, :2] - viapoints[:, None, :], axis=2)
            self.via_pose = 1 + d.argmin(axis=1)
        else:
            self.via_pose = np.zeros(0, dtype=np.int64)
        self.viapoints = viapoints
        self.human_via = [b.poses.copy() for b in bands[1:]]  # the prediction, fixed per outer
        self.deps = [_band_deps(b, with_goal_acc=k == 0) for k, b in enumerate(bands)]
        h = np.asarray(human_xyv).reshape(-1, 4)
        near = h.shape[0] and np.hypot(h[:, 0], h[:, 1]).min()
        self.safety_on = config.use_human_robot_safety_c and bool(
            h.shape[0] and near < config.human_robot_safety_active_dist_m
        )

    # -- residual blocks: (sqrt weight * error, dependency rows) --------------------------------

    def _blocks(self, z: np.ndarray) -> list[tuple[np.ndarray, np.ndarray]]:
        cfg, eps = self.cfg, self.cfg.penalty_epsilon
        blocks: list[tuple[np.ndarray, np.ndarray]] = []
        unpacked = [_unpack(z, b) for b in self.bands]
        kin = [_kinematics(p, t) for p, t in unpacked]

        def add(weight: float, err: np.ndarray, deps: np.ndarray) -> None:
            blocks.append((np.sqrt(weight) * np.asarray(err, dtype=np.float64), deps))

        # Robot band.
        rp, rdt = unpacked[0]
        rk, rb = kin[0], self.bands[0]
        dep = self.deps[0]
        add(
            cfg.weight_max_vel_x,
            _bound_interval(rk["v"], -cfg.max_vel_x_backwards_mps, cfg.max_vel_x_mps, eps),
            dep["vel"],
        )
        add(
            cfg.weight_max_vel_theta,
            _bound_interval(rk["omega"], -cfg.max_vel_theta_radps, cfg.max_vel_theta_radps, eps),
            dep["vel"],
        )
        v0, w0 = self.robot_vel
        lim_a, lim_t = cfg.acc_lim_x_mps2, cfg.acc_lim_theta_radps2
        add(
            cfg.weight_acc_lim_x,
            _bound_interval(_accel(rk["v"], rdt, v0, 0.0), -lim_a, lim_a, eps),
            dep["acc"],
        )
        add(
            cfg.weight_acc_lim_theta,
            _bound_interval(_accel(rk["omega"], rdt, w0, 0.0), -lim_t, lim_t, eps),
            dep["acc"],
        )
        add(cfg.weight_kinematics_nh, rk["nh"], dep["kin"])
        add(cfg.weight_kinematics_forward_drive, _bound_below(rk["ahead"], 0.0, 0.0), dep["kin"])
        add(cfg.weight_optimaltime, rdt, dep["time"])
        dist = self.field.at(rp[1:-1, :2])
        add(
            cfg.weight_obstacle * self.obstacle_scale,
            _bound_below(dist, cfg.min_obstacle_dist_m, eps),
            dep["pose"],
        )
        add(cfg.weight_inflation, _bound_below(dist, cfg.inflation_dist_m, 0.0), dep["pose"])
        if self.via_pose.size:
            err = np.linalg.norm(rp[self.via_pose, :2] - self.viapoints, axis=1)
            add(cfg.weight_viapoint, err, rb.pose_idx[self.via_pose, :2])

        # Human bands and human-robot edges.
        for j, (hb, (hp, hdt), hk) in enumerate(
            zip(self.bands[1:], unpacked[1:], kin[1:], strict=True)
        ):
            xyv = self.human_xyv[j]
            speed = float(np.hypot(xyv[2], xyv[3]))
            hdep = self.deps[j + 1]
            add(
                cfg.weight_max_human_vel_x,
                _bound_interval(
                    hk["v"], -cfg.max_human_vel_x_backwards_mps, cfg.max_human_vel_x_mps, eps
                ),
                hdep["vel"],
            )
            nominal = max(cfg.min_nominal_human_vel_mps, speed)
            add(cfg.weight_nominal_human_vel_x, np.abs(nominal - hk["v"]), hdep["vel"])
            lim = cfg.max_human_vel_theta_radps
            add(
                cfg.weight_max_human_vel_theta,
                _bound_interval(hk["omega"], -lim, lim, eps),
                hdep["vel"],
            )
            la, lt = cfg.human_acc_lim_x_mps2, cfg.human_acc_lim_theta_radps2
            add(
                cfg.weight_human_acc_lim_x,
                _bound_interval(_accel(hk["v"], hdt, speed, None), -la, la, eps),
                hdep["acc"],
            )
            add(
                cfg.weight_human_acc_lim_theta,
                _bound_interval(_accel(hk["omega"], hdt, 0.0, None), -lt, lt, eps),
                hdep["acc"],
            )
            add(cfg.weight_kinematics_nh, hk["nh"], hdep["kin"])
            add(cfg.weight_human_optimaltime, hdt, hdep["time"])
            add(
                cfg.weight_human_viapoint,
                np.linalg.norm(hp[1:-1, :2] - self.human_via[j][1:-1, :2], axis=1),
                hdep["pose"],
            )
            add(
                cfg.weight_obstacle * self.obstacle_scale,
                _bound_below(self.field.at(hp[1:-1, :2]), cfg.human_radius_m, eps),
                hdep["pose"],
            )
            self._human_robot(add, rp, rk, rb, hp, hk, hb)
        return blocks

    def _human_robot(
        self,
        add: Callable[[float, np.ndarray, np.ndarray], None],
        rp: np.ndarray,
        rk: dict[str, np.ndarray],
        rb: _Band,
        hp: np.ndarray,
        hk: dict[str, np.ndarray],
        hb: _Band,
    ) -> None:
        cfg, eps = self.cfg, self.cfg.penalty_epsilon
        n, m = rp.shape[0], hp.shape[0]
        i = np.arange(1, min(n, m))
        if i.size == 0:
            return
        sr, sh = np.minimum(i, n - 2), np.minimum(i, m - 2)  # segment giving pose i's velocity
        deps = np.column_stack(
            [
                rb.pose_idx[sr],
                rb.pose_idx[sr + 1],
                rb.dt_idx[sr],
                hb.pose_idx[sh],
                hb.pose_idx[sh + 1],
                hb.dt_idx[sh],
            ]
        )
        rel = hp[i, :2] - rp[i, :2]  # robot -> human
        dist = np.linalg.norm(rel, axis=1)
        v_r, v_h = rk["vel_xy"][sr], hk["vel_xy"][sh]
        if self.safety_on:
            gap = cfg.min_human_robot_dist_m + eps - (dist - cfg.human_radius_m)
            add(cfg.weight_human_robot_safety, np.where(gap > 0, gap * gap + gap, 0.0), deps)
        if cfg.use_human_robot_ttc_c:
            big_c, big_v = rel, v_r - v_h
            radius = cfg.robot_radius_m + cfg.human_radius_m
            cv = (big_c * big_v).sum(axis=1)
            vv = (big_v * big_v).sum(axis=1)
            f = cv * cv - vv * (dist * dist - radius * radius)
            with np.errstate(invalid="ignore", divide="ignore"):
                ttc = np.where((cv > 0) & (f > 0), (cv - np.sqrt(np.maximum(f, 0))) / vv, np.inf)
            ttc = np.where(dist <= radius, 0.0, ttc)
            err = np.maximum(cfg.ttc_threshold_s + eps - ttc, 0.0)
            if cfg.scale_human_robot_ttc_c:
                err = cfg.human_robot_ttc_scale_alpha * err / np.maximum(dist * dist, 1e-6)
            add(cfg.weight_human_robot_ttc, err, deps)
        if cfg.use_human_robot_rel_vel_c:
            approach = np.maximum(((v_r - v_h) * rel).sum(axis=1), 0.0)
            c = (approach + np.linalg.norm(v_r, axis=1) + 1.0) / np.maximum(dist, 1e-6)
            add(
                cfg.weight_human_robot_rel_vel,
                np.maximum(c - (cfg.rel_vel_cost_threshold - eps), 0.0),
                deps,
            )
        if cfg.use_human_robot_visi_c:
            head_h = np.column_stack([np.cos(hp[i, 2]), np.sin(hp[i, 2])])
            head_r = np.column_stack([np.cos(rp[i, 2]), np.sin(rp[i, 2])])
            cos_psi = -(head_h * rel).sum(axis=1) / np.maximum(dist, 1e-9)  # human -> robot
            behind = cos_psi <= np.cos(np.deg2rad(cfg.fov_deg)) + 1e-12
            behind &= (head_h * head_r).sum(axis=1) >= 0.0
            c = np.where(behind, 5.0 * 2.0 ** (-(rel[:, 0] ** 2)) * 2.0 ** (-(rel[:, 1] ** 2)), 0)
            add(
                cfg.weight_human_robot_visibility,
                np.maximum(c - (cfg.visibility_cost_threshold - eps), 0.0),
                deps,
            )

    def residuals(self, z: np.ndarray) -> np.ndarray:
        return np.concatenate([r for r, _ in self._blocks(z)])

    def sparsity(self, z: np.ndarray) -> sparse.csr_matrix:
        rows, cols = [], []
        offset = 0
        for r, deps in self._blocks(z):
            d = np.asarray(deps).reshape(r.shape[0], -1)
            rr, cc = np.nonzero(d >= 0)
            rows.append(rr + offset)
            cols.append(d[rr, cc])
            offset += r.shape[0]
        rows_a, cols_a = np.concatenate(rows), np.concatenate(cols)
        data = np.ones(rows_a.shape[0])
        return sparse.csr_matrix((data, (rows_a, cols_a)), shape=(offset, z.shape[0]))


def optimise_bands(
    path_robot: np.ndarray,
    humans_xyv: np.ndarray,
    costmap: Costmap | None,
    config: HatebConfig | None = None,
    *,
    robot_vel: tuple[float, float] = (0.0, 0.0),
) -> HatebBands:
    """Optimise the robot band (on the first metres of ``path_robot``) and the humans' bands.

    ``humans_xyv`` (n, 4) holds x, y, vx, vy (robot frame at t) of the humans that get bands
    (see ``select_humans``); ``robot_vel`` is the robot's current (v m/s, omega rad/s). The robot
    starts at the origin heading +x. Deterministic: same inputs, same bands.
    """
    cfg = config or HatebConfig()
    field = DistanceField.from_costmap(costmap)
    humans = np.asarray(humans_xyv, dtype=np.float64).reshape(-1, 4)
    raw = [init_robot_band(path_robot, cfg)] + [init_human_band(h, cfg) for h in humans]
    if cfg.teb_autosize:  # TEB resizes at the start of every outer iteration, the first included
        raw = [auto_resize(p, t, cfg) for p, t in raw]
    viapoints = np.zeros((0, 2))
    if cfg.global_plan_viapoint_sep_m > 0:
        prefix = plan_prefix(path_robot, cfg.max_global_plan_lookahead_dist_m)
        s = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(prefix, axis=0), axis=1))])
        si = np.arange(cfg.global_plan_viapoint_sep_m, s[-1], cfg.global_plan_viapoint_sep_m)
        viapoints = np.column_stack(
            [np.interp(si, s, prefix[:, 0]), np.interp(si, s, prefix[:, 1])]
        )
    cost, nfev, scale = 0.0, 0, 1.0
    for outer in range(cfg.no_outer_iterations):
        if cfg.teb_autosize and outer > 0:
            raw = [auto_resize(p, t, cfg) for p, t in raw]
        bands, z0 = _layout(raw)
        problem = _Problem(bands, humans, robot_vel, field, cfg, scale, viapoints)
        if z0.size == 0:
            break
        lb = np.full(z0.shape, -np.inf)
        for b in bands:
            lb[b.dt_idx] = cfg.min_dt_s
        z0 = np.maximum(z0, lb)
        sol = least_squares(
            problem.residuals,
            z0,
            jac="2-point",
            jac_sparsity=problem.sparsity(z0),
            bounds=(lb, np.inf),
            method="trf",
            tr_solver="lsmr",
            max_nfev=cfg.max_nfev_per_outer,
            x_scale=1.0,
        )
        raw = [_unpack(sol.x, b) for b in bands]
        cost, nfev = float(sol.cost), nfev + int(sol.nfev)
        scale *= cfg.weight_adapt_factor
    robot, *human_bands = (_stack(p, t) for p, t in raw)
    return HatebBands(robot=robot, humans=tuple(human_bands), cost=cost, nfev=nfev)


def _stack(poses: np.ndarray, dt: np.ndarray) -> np.ndarray:
    return np.column_stack([poses, np.append(dt, 0.0)])


def human_robot_clearance_m(bands: HatebBands, human_radius_m: float) -> np.ndarray:
    """Per human: min over linked poses i >= 1 of (robot-human distance - human radius)."""
    out = []
    for h in bands.humans:
        k = min(h.shape[0], bands.robot.shape[0])
        d = np.linalg.norm(bands.robot[1:k, :2] - h[1:k, :2], axis=1) - human_radius_m
        out.append(d.min() if d.size else np.inf)
    return np.array(out)
