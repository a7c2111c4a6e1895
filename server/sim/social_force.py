"""Pedestrians: Helbing & Molnár's social-force model, vectorised over people with numpy.

Each walker accelerates towards its next waypoint (relaxation time ``tau_s``) and is pushed by
exponential repulsions from other people, from walls, and from the robot, which is treated as
one more (larger, more respected) agent. Person–person forces are anisotropic: people react
more to what is in front of them. Standing people (queues, conversational groups) do not
integrate forces; they sway a few centimetres around their spot.

Two hard guards keep the generated data physically valid whatever the forces do: a walker is
projected out of any wall it would penetrate and out of the robot's footprint (a real person
steps aside; a simulated one must not tunnel).

Forces alone can balance out: a walker head-on with the stopped robot in a corridor, or one
pressed against a wall, would stand still forever (and the robot waiting for it with it). So a
walker that has made no progress towards its waypoint for ``sidestep_after_s`` steps aside
(its desired direction turns away from the robot, or to its right), and one still stuck after
``give_up_after_s`` gives that waypoint up (the last one: it leaves the scene). While stepping
aside it also keeps less distance from the robot and the walls, squeezing past in a narrow
corridor.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from server.sim.geometry import point_segment_vectors


@dataclass(frozen=True)
class SocialForceParams:
    tau_s: float = 0.5  # relaxation time towards the desired velocity
    a_person_mps2: float = 4.0  # person–person repulsion strength
    b_person_m: float = 0.35  # and its range
    anisotropy: float = 0.35  # weight of influences from behind (1 = isotropic)
    a_robot_mps2: float = 6.0
    b_robot_m: float = 0.5
    a_wall_mps2: float = 10.0
    b_wall_m: float = 0.2
    max_speed_factor: float = 1.3  # speed cap relative to the preferred speed
    waypoint_reach_m: float = 0.7
    wall_guard_m: float = 0.03  # extra clearance enforced by the wall projection
    robot_guard_m: float = 0.12  # extra clearance enforced by the robot projection
    progress_m: float = 0.3  # getting this much closer to the waypoint counts as progress
    sidestep_after_s: float = 1.5  # no progress this long: step aside
    sidestep_deg: float = 60.0  # how far the desired direction turns when stepping aside
    give_up_after_s: float = 8.0  # no progress this long: skip the waypoint / leave
    squeeze_robot_factor: float = 0.35  # robot repulsion while stepping aside
    squeeze_wall_factor: float = 0.4  # wall repulsion while stepping aside


@dataclass
class PedestrianScript:
    """How one scripted pedestrian appears, moves and leaves."""

    pid: int
    situation: int  # index into the bag's situation list
    start_xy: tuple[float, float]
    waypoints: list[tuple[float, float]]  # walkers: vanish at the last one
    speed_mps: float  # preferred speed (0 for standing people)
    radius_m: float
    trigger_s_m: float  # appears when the robot's lane position passes this
    standing: bool = False
    leave_s_m: float = float("inf")  # standing people leave when the robot passes this


class Crowd:
    """State of all scripted pedestrians of one bag (inactive ones are kept but ignored)."""

    def __init__(self, scripts: list[PedestrianScript], params: SocialForceParams) -> None:
        self.p = params
        self.scripts = scripts
        n = len(scripts)
        self.pid = np.array([s.pid for s in scripts], dtype=int)
        self.pos = np.array([s.start_xy for s in scripts], dtype=float).reshape(n, 2)
        self.anchor = self.pos.copy()
        self.vel = np.zeros((n, 2))
        self.v0 = np.array([s.speed_mps for s in scripts], dtype=float)
        self.radius = np.array([s.radius_m for s in scripts], dtype=float)
        self.standing = np.array([s.standing for s in scripts], dtype=bool)
        self.trigger_s = np.array([s.trigger_s_m for s in scripts], dtype=float)
        self.leave_s = np.array([s.leave_s_m for s in scripts], dtype=float)
        w_max = max([len(s.waypoints) for s in scripts] + [1])
        self.wps = np.zeros((n, w_max, 2))
        self.n_wp = np.zeros(n, dtype=int)
        for k, s in enumerate(scripts):
            if s.waypoints:
                self.wps[k, : len(s.waypoints)] = s.waypoints
                self.n_wp[k] = len(s.waypoints)
        self.wp_idx = np.zeros(n, dtype=int)
        self.best_d = np.full(n, np.inf)  # closest approach to the current waypoint so far
        self.stall_s = np.zeros(n)  # time since the last progress towards it
        self.active = np.zeros(n, dtype=bool)
        self.done = np.zeros(n, dtype=bool)
        self.phase = (self.pid * 2.399) % (2 * np.pi)  # golden-angle phases: deterministic sway

    def update_membership(self, robot_s_m: float) -> None:
        """Spawn people whose trigger the robot passed; retire standing people it has left."""
        spawn = ~self.active & ~self.done & (robot_s_m >= self.trigger_s)
        self.active |= spawn
        leave = self.active & self.standing & (robot_s_m >= self.leave_s)
        self.active &= ~leave
        self.done |= leave

    def step(
        self,
        t_s: float,
        dt_s: float,
        walls: np.ndarray,
        robot_xy: np.ndarray,
        robot_radius_m: float,
    ) -> None:
        p = self.p
        idx = np.flatnonzero(self.active)
        if len(idx) == 0:
            return
        st = idx[self.standing[idx]]
        if len(st):
            sway = 0.02 * np.stack(
                [np.sin(0.7 * t_s + self.phase[st]), np.cos(0.5 * t_s + self.phase[st])], axis=1
            )
            new = self.anchor[st] + sway
            self.vel[st] = (new - self.pos[st]) / dt_s
            self.pos[st] = new
        wk = idx[~self.standing[idx]]
        if len(wk) == 0:
            return
        pos, vel = self.pos[wk], self.vel[wk]
        target = self.wps[wk, self.wp_idx[wk]]
        to_t = target - pos
        dist_t = np.linalg.norm(to_t, axis=1)
        reached = dist_t < p.waypoint_reach_m
        last = self.wp_idx[wk] >= self.n_wp[wk] - 1
        # Progress bookkeeping: stuck walkers step aside, then give the waypoint up.
        better = dist_t < self.best_d[wk] - p.progress_m
        self.best_d[wk] = np.where(better, dist_t, self.best_d[wk])
        stall = np.where(better, 0.0, self.stall_s[wk] + dt_s)
        give_up = stall > p.give_up_after_s
        finished = (reached | give_up) & last
        advance = (reached | give_up) & ~last
        self.wp_idx[wk] = np.where(advance, self.wp_idx[wk] + 1, self.wp_idx[wk])
        self.best_d[wk] = np.where(advance, np.inf, self.best_d[wk])
        self.stall_s[wk] = np.where(advance | give_up, 0.0, stall)
        e = to_t / np.maximum(dist_t, 1e-9)[:, None]
        aside = self.stall_s[wk] > p.sidestep_after_s
        if np.any(aside):
            # Turn away from the robot (to the right when it is dead ahead or far away).
            nl = np.column_stack([-e[:, 1], e[:, 0]])
            rel = robot_xy - pos
            near = np.hypot(*rel.T) < self.radius[wk] + robot_radius_m + 2.0
            robot_right = np.einsum("ij,ij->i", rel, nl) < -0.05
            side = np.where(near & robot_right, 1.0, -1.0)  # +1: to the walker's left
            a = np.deg2rad(p.sidestep_deg)
            e_side = np.cos(a) * e + np.sin(a) * side[:, None] * nl
            # Next to the robot: walk round it (tangent to it, on the chosen side).
            ru_w = -rel / np.maximum(np.hypot(*rel.T), 1e-9)[:, None]
            tan = np.column_stack([-ru_w[:, 1], ru_w[:, 0]])
            tan *= np.where(np.einsum("ij,ij->i", tan, side[:, None] * nl) < 0, -1.0, 1.0)[:, None]
            e_side = np.where(near[:, None], tan, e_side)
            e = np.where(aside[:, None], e_side, e)
        force = (self.v0[wk, None] * e - vel) / p.tau_s

        # Person–person (all active people push walkers), anisotropic.
        others = self.pos[idx]
        diff = pos[:, None, :] - others[None, :, :]  # from other to me
        d = np.linalg.norm(diff, axis=2)
        n_ij = diff / np.maximum(d, 1e-9)[..., None]
        r_ij = self.radius[wk, None] + self.radius[idx][None, :]
        mag = p.a_person_mps2 * np.exp((r_ij - d) / p.b_person_m)
        cos_phi = -np.einsum("ik,ijk->ij", e, n_ij)
        mag *= p.anisotropy + (1 - p.anisotropy) * (1 + cos_phi) / 2
        mag[d < 1e-6] = 0.0  # self
        force += (mag[..., None] * n_ij).sum(axis=1)

        # Robot as an agent people keep well away from.
        rd = pos - robot_xy
        rn = np.linalg.norm(rd, axis=1)
        ru = rd / np.maximum(rn, 1e-9)[:, None]
        # A walker stepping aside squeezes past (closer than it would choose to otherwise).
        a_robot = np.where(aside, p.a_robot_mps2 * p.squeeze_robot_factor, p.a_robot_mps2)
        force += (a_robot * np.exp((self.radius[wk] + robot_radius_m - rn) / p.b_robot_m))[
            :, None
        ] * ru

        if len(walls):
            wd, wu = point_segment_vectors(pos, walls)
            a_wall = np.where(aside, p.a_wall_mps2 * p.squeeze_wall_factor, p.a_wall_mps2)
            wmag = a_wall[:, None] * np.exp((self.radius[wk, None] - wd) / p.b_wall_m)
            force += (wmag[..., None] * wu).sum(axis=1)

        vel = vel + force * dt_s
        speed = np.linalg.norm(vel, axis=1)
        cap = p.max_speed_factor * self.v0[wk]
        vel *= np.minimum(1.0, cap / np.maximum(speed, 1e-9))[:, None]
        new = pos + vel * dt_s
        # Robot first, walls last: never being inside a wall is the invariant that must hold.
        new = self._guard_robot(new, robot_xy, robot_radius_m, self.radius[wk])
        new = self._guard_walls(new, walls, self.radius[wk])
        self.vel[wk] = (new - pos) / dt_s
        self.pos[wk] = new
        done = wk[finished]
        self.active[done] = False
        self.done[done] = True

    def _guard_walls(self, xy: np.ndarray, walls: np.ndarray, r: np.ndarray) -> np.ndarray:
        if len(walls) == 0:
            return xy
        for _ in range(2):  # two passes settle corners touching two walls
            wd, wu = point_segment_vectors(xy, walls)
            pen = np.maximum(r[:, None] + self.p.wall_guard_m - wd, 0.0)
            xy = xy + (pen[..., None] * wu).sum(axis=1)
        return xy

    def _guard_robot(self, xy, robot_xy, robot_r: float, r: np.ndarray) -> np.ndarray:
        d = xy - robot_xy
        n = np.linalg.norm(d, axis=1)
        need = r + robot_r + self.p.robot_guard_m
        pen = np.maximum(need - n, 0.0)
        return xy + d / np.maximum(n, 1e-9)[:, None] * pen[:, None]
