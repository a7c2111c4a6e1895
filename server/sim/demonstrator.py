"""The robot's driver: a careful human tele-operator imitated by a lane follower with manners.

It follows the route's hand-authored lane (right of the walkway centreline) with pure pursuit
and only ever changes two things: a lateral offset from the lane and the speed. It never
searches for a path (no graph search, no costmap) — which is exactly why a geometric
shortest-path planner agrees with it on open walkways and disagrees in social situations.

Rules, in the order they shape the command:

- Lateral: every person near the lane ahead (within ~7 s or 12 m) blocks the lateral band
  ``l_enc ± (radii + clearance)`` around where they will be when the robot reaches them
  (1.0 m clearance for walkers, 1.2 m for standing people). The driver picks the free offset
  closest to its lane, preferring to pass oncoming people on the right and slower or standing
  ones on the left, within the room left by walls and the walkway edge. A queue therefore gets
  passed around its end, a conversational group widely. When no offset is free it keeps its
  line and follows (same direction) or stops and waits (oncoming) instead of squeezing past.
- Speed: cruise speed in the open; slower the closer people are and the more of them there
  are; yields to anyone about to cross its lane (stops until they have passed); stops short of
  a doorway and pulls right while somebody is coming through; creeps round blind corners and
  takes them wide; slows for curvature and stops at the end of its lane.
- After waiting a long time the clearances shrink slowly, as a human would eventually ask
  people to let it through, and after ``nudge_after_s`` blocked it edges forward towards
  whoever blocks it (down to ``nudge_gap_m``) so they step aside — waiting is never for
  ever; nothing ever lets it get closer than an emergency margin.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from server.sim.config import RobotSpec
from server.sim.geometry import wrap_angle
from server.sim.route import Route


def _clip(x: float, lo: float, hi: float) -> float:
    """Scalar clip (np.clip on Python floats costs microseconds, called ~10 times a step)."""
    return float(min(max(x, lo), hi))


@dataclass(frozen=True)
class DemonstratorParams:
    clearance_walker_m: float = 1.0  # surface-to-surface when passing a walker
    clearance_standing_m: float = 1.2  # standing people / groups get more room
    wall_margin_m: float = 0.2  # kept from walls beyond the footprint
    lateral_rate_mps: float = 0.5  # how fast the lateral offset may change
    horizon_s: float = 7.0  # people considered this long before the encounter
    horizon_m: float = 12.0
    follow_gap_m: float = 1.2  # surface gap kept behind a walker it cannot pass
    wait_gap_m: float = 1.8  # surface gap when stopping for someone coming at it
    door_wait_m: float = 2.8  # stop this far before a doorway someone is coming through
    blind_speed_mps: float = 0.55
    blind_before_m: float = 6.0
    blind_after_m: float = 2.0
    emergency_gap_m: float = 0.35
    nudge_after_s: float = 6.0  # blocked this long: edge forward to signal "let me through"
    nudge_gap_m: float = 0.8  # the closest it edges up to (surface gap)
    lat_accel_mps2: float = 0.8


@dataclass
class RobotState:
    """Pose in the odom (= world) frame and the last command."""

    x_m: float
    y_m: float
    yaw_rad: float
    v_mps: float = 0.0  # forward, base_link
    vy_mps: float = 0.0  # lateral, base_link (Spot only)
    w_radps: float = 0.0
    s_m: float = 0.0  # progress along the lane
    l_m: float = 0.0  # lateral offset from the lane


@dataclass
class People:
    """What the tele-operator sees: active pedestrians in the odom frame."""

    xy: np.ndarray  # (P, 2)
    vel: np.ndarray  # (P, 2)
    radius: np.ndarray  # (P,)
    standing: np.ndarray  # (P,) bool


class Demonstrator:
    def __init__(
        self, route: Route, robot: RobotSpec, v_cruise_mps: float, params: DemonstratorParams
    ) -> None:
        self.route, self.lane, self.robot, self.p = route, route.lane, robot, params
        self.v_cruise = v_cruise_mps
        self.l_cmd: float = 0.0
        self.t_blocked_s = 0.0
        self.t_stopped_s = 0.0
        self.gates_s = np.array([f.s_m for f in route.features if f.kind == "gate"])
        blind = [f for f in route.features if f.kind == "node" and f.blind]
        self.blind_s = np.array([f.s_m for f in blind])
        self.blind_turn = np.array([f.turn for f in blind])

    def _bounds(self, s0: float, s1: float) -> tuple[float, float]:
        lane, r = self.lane, self.robot.radius_m + self.p.wall_margin_m
        i0, i1 = int(lane.index(s0)), int(lane.index(s1)) + 1
        hi = float(lane.bound_left_m[i0:i1].min()) - r
        lo = -(float(lane.bound_right_m[i0:i1].min()) - r)
        if hi < lo:
            hi = lo = 0.5 * (hi + lo)
        return lo, hi

    def _choose_lateral(
        self,
        cand: np.ndarray,
        l_enc: np.ndarray,
        gap: np.ndarray,
        oncoming: np.ndarray,
        l_pref: float,
    ) -> tuple[bool, float]:
        """Free lateral offset nearest the preferred one (pass oncoming people on the right)."""
        inside = np.abs(cand[:, None] - l_enc[None, :]) < gap[None, :]
        wrong = np.where(
            oncoming[None, :], cand[:, None] > l_enc[None, :], cand[:, None] < l_enc[None, :]
        )
        near_lane = np.abs(l_enc - l_pref) < gap + 0.5
        cost = np.abs(cand - l_pref) + 0.3 * np.abs(cand - self.l_cmd)
        cost = cost + 0.6 * (wrong & near_lane[None, :]).sum(axis=1)
        feasible = ~inside.any(axis=1)
        if not feasible.any():
            return False, 0.0
        return True, float(cand[np.argmin(np.where(feasible, cost, np.inf))])

    def step(self, st: RobotState, people: People, dt_s: float) -> tuple[float, float, float]:
        """Command (v, vy, w) in base_link for the next ``dt_s``; updates ``st.s_m/l_m``."""
        p, lane, robot = self.p, self.lane, self.robot
        pos = np.array([st.x_m, st.y_m])
        s_arr, l_arr = lane.project(pos[None], st.s_m, 1.0, 3.0)
        st.s_m, st.l_m = float(s_arr[0]), float(l_arr[0])
        s_r = st.s_m
        heading = np.array([np.cos(st.yaw_rad), np.sin(st.yaw_rad)])
        patient = self.t_stopped_s < 12.0  # after a long wait, stop yielding to everyone
        relax = max(0.45, 1.0 - 0.08 * self.t_blocked_s)

        # People in lane coordinates.
        near = np.flatnonzero(np.hypot(*(people.xy - pos).T) < 25.0) if len(people.xy) else []
        xy, vel = people.xy[near], people.vel[near]
        rad, standing = people.radius[near], people.standing[near]
        if len(near):
            s_p, l_p = lane.project(xy, s_r, 6.0, 20.0)
            k = lane.index(s_p)
            v_s = np.einsum("ij,ij->i", vel, lane.tangent[k])
            v_l = np.einsum("ij,ij->i", vel, lane.left[k])
        else:
            s_p = l_p = v_s = v_l = np.zeros(0)
        ds = s_p - s_r
        r_sum = robot.radius_m + rad
        v_ref = max(st.v_mps, 0.8)

        # --- lateral choice -------------------------------------------------------------
        l_pref = 0.0
        door_wait = False
        door_stop = 0.0
        if len(self.gates_s):
            dsd = self.gates_s - s_r
            for sd, dd in zip(self.gates_s, dsd, strict=True):
                if 1.0 < dd < 9.0 and patient:
                    coming = (s_p > sd - 1.5) & (s_p < sd + 6.0) & (np.abs(l_p) < 2.0)
                    coming &= v_s < -0.2
                    if np.any(coming):
                        door_wait = True
                        door_stop = dd - p.door_wait_m
        if len(self.blind_s):
            dsb = self.blind_s - s_r
            zone = (dsb > -p.blind_after_m) & (dsb < p.blind_before_m)
            if np.any(zone):
                turn = int(self.blind_turn[np.flatnonzero(zone)[0]])
                l_pref = 0.5 if turn < 0 else -0.2  # wide: away from the hidden inner corner
        lo, hi = self._bounds(s_r - 0.5, s_r + 1.0)
        if door_wait:
            l_pref = lo
        closing = np.maximum(max(v_ref, self.v_cruise) - v_s, 0.3)
        tau = np.maximum(ds - r_sum, 0.0) / closing
        relevant = (ds > -(r_sum + 0.3)) & (ds < p.horizon_m) & (np.abs(l_p) < 6.0)
        relevant &= (tau < p.horizon_s) | (ds < 4.0)
        clear = np.where(standing, p.clearance_standing_m, p.clearance_walker_m) * relax
        gap = r_sum + clear
        l_enc = l_p + v_l * np.minimum(tau, 2.0)
        cand = np.arange(lo, hi + 1e-9, 0.05) if hi > lo else np.array([lo])
        blocked = squeeze = False
        block_idx = np.zeros(0, dtype=int)
        ri = np.flatnonzero(relevant)
        if len(ri):
            ok, l_goal = self._choose_lateral(cand, l_enc[ri], gap[ri], v_s[ri] < -0.3, l_pref)
            if not ok:
                # Full clearance impossible: pass slowly with less room if that exists.
                squeeze, (ok, l_goal) = (
                    True,
                    self._choose_lateral(
                        cand, l_enc[ri], r_sum[ri] + 0.6 * clear[ri], v_s[ri] < -0.3, l_pref
                    ),
                )
            if not ok:
                blocked = True
                l_goal = _clip(self.l_cmd, lo, hi)
                block_idx = ri[np.abs(self.l_cmd - l_enc[ri]) < gap[ri]]
        else:
            l_goal = _clip(l_pref, lo, hi)
        step_l = p.lateral_rate_mps * dt_s
        self.l_cmd = _clip(_clip(l_goal, self.l_cmd - step_l, self.l_cmd + step_l), lo, hi)

        # --- speed ----------------------------------------------------------------------
        v_des = self.v_cruise
        rel = xy - pos
        dist = np.hypot(*rel.T) if len(near) else np.zeros(0)
        surf = dist - r_sum
        ahead = (rel @ heading) > 0 if len(near) else np.zeros(0, dtype=bool)
        if np.any(ahead):
            # Anyone ahead slows a careful driver; someone in its line slows it much more.
            v_des = min(v_des, 0.55 + 0.35 * max(float(surf[ahead].min()), 0.0))
            in_line = ahead & (np.abs(l_enc - self.l_cmd) < gap)
            if np.any(in_line):
                v_des = min(v_des, 0.3 + 0.45 * max(float(surf[in_line].min()) - 0.4, 0.0))
        if squeeze:
            v_des = min(v_des, 0.5)
        n_close = int(np.sum(dist < 6.0))
        v_des = min(v_des, max(0.4, self.v_cruise - 0.06 * n_close))
        if blocked and len(block_idx):
            front = block_idx[ds[block_idx] > 0]
            if len(front):
                j = front[np.argmin(ds[front])]
                room = ds[j] - r_sum[j]
                wait_gap = p.wait_gap_m
                if self.t_blocked_s > p.nudge_after_s:
                    wait_gap = max(
                        p.nudge_gap_m, wait_gap - 0.25 * (self.t_blocked_s - p.nudge_after_s)
                    )
                if v_s[j] > 0.2:
                    v_des = min(v_des, v_s[j] + 0.7 * (room - p.follow_gap_m))
                else:
                    v_des = min(v_des, 0.7 * (room - wait_gap))
        if patient and len(near):
            g_cross = r_sum + 0.6
            crossing = (np.abs(v_l) > 0.35) & (ds > -0.3) & (ds < 9.0) & (np.abs(l_p) < 7.0)
            toward = l_p * v_l < 0
            in_lane = np.abs(l_p - self.l_cmd) < g_cross
            t_arrive = np.maximum(np.abs(l_p) - g_cross, 0.0) / np.maximum(np.abs(v_l), 0.1)
            t_leave = (np.abs(l_p) + g_cross) / np.maximum(np.abs(v_l), 0.1)
            t_robot = np.maximum(ds - r_sum, 0.0) / max(st.v_mps, 0.5)
            conflict = crossing & (
                (toward & (t_robot < t_leave + 1.0) & (t_arrive < t_robot + 2.5)) | in_lane
            )
            if np.any(conflict):
                room = float(np.min(ds[conflict] - r_sum[conflict]))
                v_des = min(v_des, 0.8 * max(room - 1.0, 0.0))
        if door_wait:
            v_des = min(v_des, 0.8 * max(door_stop, 0.0))
        if len(self.blind_s) and np.any(
            (self.blind_s - s_r > -p.blind_after_m) & (self.blind_s - s_r < p.blind_before_m)
        ):
            v_des = min(v_des, p.blind_speed_mps)
        # Pure pursuit towards the offset lane.
        ld = max(1.2, 1.0 + 0.8 * st.v_mps)
        lo_t, hi_t = self._bounds(s_r + ld - 0.2, s_r + ld + 0.2)
        target = lane.point(s_r + ld, _clip(self.l_cmd, lo_t, hi_t))
        to_t = target - pos
        alpha = float(wrap_angle(np.arctan2(to_t[1], to_t[0]) - st.yaw_rad))
        kappa = 2.0 * np.sin(alpha) / max(float(np.hypot(*to_t)), 0.3)
        v_des = min(v_des, float(np.sqrt(p.lat_accel_mps2 / max(abs(kappa), 1e-3))))
        v_des = min(v_des, 0.8 * max(lane.length_m - 2.0 - s_r, 0.0), robot.v_max_mps)
        if len(near) and np.any((surf < p.emergency_gap_m) & ahead):
            v_des = 0.0
        v_des = max(v_des, 0.0)
        decel = 3.0 if v_des == 0.0 else robot.d_max_mps2
        v = _clip(float(v_des), st.v_mps - decel * dt_s, st.v_mps + robot.a_max_mps2 * dt_s)
        w = _clip(v * kappa, -robot.w_max_radps, robot.w_max_radps)
        w = _clip(w, st.w_radps - 4.0 * dt_s, st.w_radps + 4.0 * dt_s)
        vy = 0.0
        if robot.holonomic:
            vy = _clip(0.5 * (self.l_cmd - st.l_m), -0.2, 0.2)
        # Bookkeeping for patience.
        self.t_stopped_s = self.t_stopped_s + dt_s if v < 0.05 else 0.0
        if blocked and v < 0.1:
            self.t_blocked_s += dt_s
        elif v > 0.3:
            self.t_blocked_s = 0.0
        return v, vy, w
