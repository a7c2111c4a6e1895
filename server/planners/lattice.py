"""Search core of the Kollmitz et al. time-bounded lattice planner (planners.md §3.3).

``lattice_planner/TBPlanner`` (class AStarLattice) searches states (x, y, θ, v, ω, t) with
A* on ``way_cost + heuristic``. Keys are (grid cell, angle index, v index, ω index) with one
visited set per time step; the time index is capped at ``n_time_steps - 1`` so later states
share the last set while their real time keeps growing. A state is marked visited when it is
generated, so a later, cheaper duplicate is discarded (as in ``AStarLattice::createState``).

Everything here is numba-compiled: visited sets are one dense bitmap over
(time step, cell, angle, v, ω), states live in preallocated arrays and the open list is a
binary heap of (f, state id), ties broken by generation order so runs are deterministic.
"""

from __future__ import annotations

from dataclasses import dataclass

import numba as nb
import numpy as np

SQRT2 = 1.414213562  # dijkstra.cpp's constant
POT_HIGH = 1.0e10  # dijkstra.h: potential of cells the wave never reached
LETHAL_OBSTACLE = 254
NO_INFORMATION = 255


@dataclass(frozen=True)
class LatticeParams:
    """Everything the compiled search needs, in SI units (see ``HumanAwareConfig``)."""

    time_resolution_s: float
    min_vel_x_mps: float
    max_vel_x_mps: float
    acceleration_x_mps2: float
    min_vel_phi_radps: float
    max_vel_phi_radps: float
    acceleration_phi_radps2: float
    time_cost_factor: float
    step_cost_factor: float
    rotation_cost_factor: float
    environment_cost_factor: float
    lethal_cost: int
    xy_goal_tolerance_m: float
    yaw_goal_tolerance_rad: float
    n_time_steps: int
    max_expansions: int


def num_discrete_angles(acceleration_phi_radps2: float, time_resolution_s: float) -> int:
    """``StateDiscretizer::getNumDiscreteAngles``: 17 at the defaults (bins of 2π/16)."""
    return int(4.0 * np.pi / (acceleration_phi_radps2 * time_resolution_s) + 1.0) + 1


def num_velocity_levels(v_min: float, v_max: float, step: float) -> int:
    """The ``for(vel = min; vel <= max; vel += step)`` count of ``StateDiscretizer``."""
    n, v = 0, v_min
    while v <= v_max + 1e-9:  # the C++ loop hits max exactly at the defaults
        n += 1
        v += step
    return n


def heuristic_neutral_cost(params: LatticeParams, resolution_m: float) -> float:
    """Per-cell neutral cost: step cost + the time cost of crossing one cell at max speed."""
    cells_per_step = params.max_vel_x_mps * params.time_resolution_s / resolution_m
    return params.step_cost_factor + params.time_cost_factor / cells_per_step


@nb.njit(cache=True)
def _heap_push(hf, hid, size, f, sid):
    i = size
    hf[i] = f
    hid[i] = sid
    while i > 0:
        p = (i - 1) // 2
        if hf[p] < hf[i] or (hf[p] == hf[i] and hid[p] < hid[i]):
            break
        hf[p], hf[i] = hf[i], hf[p]
        hid[p], hid[i] = hid[i], hid[p]
        i = p
    return size + 1


@nb.njit(cache=True)
def _heap_pop(hf, hid, size):
    top = hid[0]
    size -= 1
    hf[0] = hf[size]
    hid[0] = hid[size]
    i = 0
    while True:
        left = 2 * i + 1
        if left >= size:
            break
        c = left
        r = left + 1
        if r < size and (hf[r] < hf[left] or (hf[r] == hf[left] and hid[r] < hid[left])):
            c = r
        if hf[i] < hf[c] or (hf[i] == hf[c] and hid[i] < hid[c]):
            break
        hf[c], hf[i] = hf[i], hf[c]
        hid[c], hid[i] = hid[i], hid[c]
        i = c
    return top, size


@nb.njit(cache=True)
def dijkstra_heuristic(
    cost_u8: np.ndarray, goal_cell: np.ndarray, neutral: float, lethal: int, allow_unknown: bool
) -> np.ndarray:
    """(H, W) cost-to-goal of every cell: 8-connected Dijkstra over the static costmap.

    Entering cell n costs ``neutral + c(n)`` straight or ``√2·neutral + c(n)`` diagonally
    (``DijkstraExpansion::calculatePotential``); cells with ``c >= lethal`` (or unknown
    without ``allow_unknown``) are never entered. The goal cell itself is seeded at 0.
    Unreached cells keep ``POT_HIGH``. Exact Dijkstra with a heap instead of navfn's
    threshold buffers, which only approximate the same order.
    """
    h, w = cost_u8.shape
    pot = np.full((h, w), POT_HIGH)
    done = np.zeros((h, w), dtype=np.bool_)
    cap = 8 * h * w + 1
    hf = np.empty(cap)
    hid = np.empty(cap, dtype=np.int64)
    gx, gy = goal_cell[0], goal_cell[1]
    if gx < 0 or gy < 0 or gx >= w or gy >= h:
        return pot
    pot[gy, gx] = 0.0
    size = _heap_push(hf, hid, 0, 0.0, gy * w + gx)
    while size > 0:
        f = hf[0]
        idx, size = _heap_pop(hf, hid, size)
        r, c = idx // w, idx % w
        if done[r, c] or f > pot[r, c]:
            continue
        done[r, c] = True
        for dr in range(-1, 2):
            for dc in range(-1, 2):
                if dr == 0 and dc == 0:
                    continue
                rr, cc = r + dr, c + dc
                if rr < 0 or cc < 0 or rr >= h or cc >= w or done[rr, cc]:
                    continue
                k = cost_u8[rr, cc]
                if k >= lethal and not (k == NO_INFORMATION and allow_unknown):
                    continue
                step = neutral if dr == 0 or dc == 0 else SQRT2 * neutral
                nf = f + step + k
                if nf < pot[rr, cc]:
                    pot[rr, cc] = nf
                    size = _heap_push(hf, hid, size, nf, rr * w + cc)
    return pot


@nb.njit(cache=True)
def _next_pose(x, y, th, v, w, dt):
    """``TrajectoryRollout::getNextPose``: exact arc (or line) at constant (v, ω)."""
    if w != 0.0:
        rad = v / w
        return (
            x + rad * (-np.sin(th) + np.sin(th + w * dt)),
            y + rad * (np.cos(th) - np.cos(th + w * dt)),
            th + w * dt,
        )
    return x + v * np.cos(th) * dt, y + v * np.sin(th) * dt, th


@nb.njit(cache=True)
def _wrap_2pi(a):
    a = a % (2.0 * np.pi)
    return a + 2.0 * np.pi if a < 0.0 else a


@nb.njit(cache=True)
def _angle_dist(a, b):
    d = (a - b) % (2.0 * np.pi)
    if d > np.pi:
        d -= 2.0 * np.pi
    return abs(d)


@nb.njit(cache=True)
def _cell(x, y, ox, oy, res, w, h):
    """costmap_2d ``worldToMap``: -1 outside the grid."""
    if x < ox or y < oy:
        return -1
    c = int((x - ox) / res)
    r = int((y - oy) / res)
    if c >= w or r >= h:
        return -1
    return r * w + c


@nb.njit(cache=True)
def _cell_cost(static_u8, social_u8, layer, cell, w):
    """``DynamicCostmap::getCost``: max of the static cost and the time layer's social cost."""
    r, c = cell // w, cell % w
    return max(np.int64(static_u8[r, c]), np.int64(social_u8[layer, r, c]))


@nb.njit(cache=True)
def lattice_astar(
    static_u8: np.ndarray,
    social_u8: np.ndarray,
    heuristic: np.ndarray,
    origin_xy: np.ndarray,
    resolution_m: float,
    start_pose: np.ndarray,
    goal_pose: np.ndarray,
    fparams: np.ndarray,
    iparams: np.ndarray,
) -> tuple[np.ndarray, bool, int]:
    """Time-bounded lattice A*; returns (states (N, 6) x, y, θ, v, ω, t_s, reached, expansions).

    ``social_u8`` is (K, H, W): the layer read for an edge is the parent's time step, capped
    at K - 1. ``goal_pose`` is (x, y, yaw), yaw NaN meaning "any heading". ``fparams`` /
    ``iparams`` are packed by ``pack_params``.
    """
    dt, vmin, vmax, accx, wmin, wmax, accw = fparams[0:7]
    time_cost, step_cost, rot_cost, env_cost = fparams[7:11]
    xy_tol, yaw_tol = fparams[11], fparams[12]
    lethal, n_t, max_exp, n_ang, n_vx, n_vw = iparams[0:6]
    h, w = static_u8.shape
    n_layers = social_u8.shape[0]
    ox, oy = origin_xy[0], origin_xy[1]
    inc = 0.5 * resolution_m / vmax  # map_index_check_time_inkr_
    vstep, wstep = accx * dt, accw * dt
    ang_bin = 2.0 * np.pi / (n_ang - 1)
    gx, gy, gyaw = goal_pose[0], goal_pose[1], goal_pose[2]

    cap = 1 + 9 * max_exp
    sx = np.empty(cap)
    sy = np.empty(cap)
    sth = np.empty(cap)
    sv = np.empty(cap)
    sw = np.empty(cap)
    sg = np.empty(cap)
    sstep = np.empty(cap, dtype=np.int64)
    scell = np.empty(cap, dtype=np.int64)
    spar = np.empty(cap, dtype=np.int64)
    sintol = np.zeros(cap, dtype=np.bool_)
    hf = np.empty(cap)
    hid = np.empty(cap, dtype=np.int64)
    per_cell = n_ang * n_vx * n_vw
    n_bits = n_t * h * w * per_cell
    visited = np.zeros(n_bits // 64 + 1, dtype=np.uint64)

    def key(t_i, cell, th, v, om):
        a_i = int(_wrap_2pi(th) / ang_bin + 0.5)
        if a_i >= n_ang - 1:
            a_i = 0
        vx_i = min(max(int(v / vstep - vmin / vstep + 0.5), 0), n_vx - 1)
        vw_i = min(max(int(om / wstep - wmin / wstep + 0.5), 0), n_vw - 1)
        return ((t_i * (h * w) + cell) * n_ang + a_i) * (n_vx * n_vw) + vx_i * n_vw + vw_i

    out = np.empty((0, 6))
    c0 = _cell(start_pose[0], start_pose[1], ox, oy, resolution_m, w, h)
    if c0 < 0:
        return out, False, 0
    sx[0], sy[0], sth[0] = start_pose[0], start_pose[1], _wrap_2pi(start_pose[2])
    sv[0], sw[0], sg[0], sstep[0], scell[0], spar[0] = 0.0, 0.0, 0.0, 0, c0, -1
    k0 = key(0, c0, sth[0], 0.0, 0.0)
    visited[k0 >> 6] |= np.uint64(1) << np.uint64(k0 & 63)
    n_states = 1
    hsize = _heap_push(hf, hid, 0, heuristic[c0 // w, c0 % w], 0)
    best = 0
    reached = False
    expansions = 0
    dvx = (0.0, vstep, -vstep)
    dvw = (0.0, wstep, -wstep)
    while hsize > 0 and expansions < max_exp and not reached:
        cur, hsize = _heap_pop(hf, hid, hsize)
        expansions += 1
        t_next = sstep[cur] + 1
        t_key = min(t_next, n_t - 1)
        layer = min(sstep[cur], n_layers - 1)
        pc = scell[cur]
        for j in range(3):
            nv = sv[cur] + dvx[j]
            if nv < vmin or nv > vmax:
                continue
            for m in range(3):
                nw = sw[cur] + dvw[m]
                if nw < wmin or nw > wmax:
                    continue
                tv = 0.5 * (sv[cur] + nv)
                tw = 0.5 * (sw[cur] + nw)
                nx, ny, nth = _next_pose(sx[cur], sy[cur], sth[cur], tv, tw, dt)
                nth = _wrap_2pi(nth)
                nc = _cell(nx, ny, ox, oy, resolution_m, w, h)
                if nc < 0:
                    continue
                kk = key(t_key, nc, nth, nv, nw)
                bit = np.uint64(1) << np.uint64(kk & 63)
                if visited[kk >> 6] & bit:
                    continue
                # swept cells: parent cell, one sample every `inc`, child cell; duplicates
                # count and off-map samples are skipped (findTrajectoryIndeces)
                k = _cell_cost(static_u8, social_u8, layer, pc, w)
                valid = k < lethal
                cost = env_cost * k
                px, py, pth = sx[cur], sy[cur], sth[cur]
                t = inc
                while valid and t < dt:
                    px, py, pth = _next_pose(px, py, pth, tv, tw, inc)
                    ci = _cell(px, py, ox, oy, resolution_m, w, h)
                    if ci >= 0:
                        k = _cell_cost(static_u8, social_u8, layer, ci, w)
                        valid = k < lethal
                        cost += env_cost * k
                    t += inc
                if valid:
                    k = _cell_cost(static_u8, social_u8, layer, nc, w)
                    valid = k < lethal
                    cost += env_cost * k
                if not valid:
                    continue
                dcol = abs(nc % w - pc % w)
                drow = abs(nc // w - pc // w)
                cell_dist = max(dcol, drow) - min(dcol, drow) + np.sqrt(2.0) * min(dcol, drow)
                cost += time_cost + step_cost * cell_dist
                cost += rot_cost * _angle_dist(nth, sth[cur])
                s = n_states
                n_states += 1
                sx[s], sy[s], sth[s], sv[s], sw[s] = nx, ny, nth, nv, nw
                sg[s] = sg[cur] + cost
                sstep[s], scell[s], spar[s] = t_next, nc, cur
                if np.hypot(nx - gx, ny - gy) < xy_tol:
                    sintol[s] = True
                    yaw_ok = np.isnan(gyaw) or _angle_dist(nth, gyaw) < yaw_tol
                    if yaw_ok and abs(nv) < 0.01 and abs(nw) < 0.01:
                        sg[s] -= 0.05 * time_cost  # waiting bonus in goal configuration
                        best = s
                        reached = True
                        break
                visited[kk >> 6] |= bit
                hsize = _heap_push(hf, hid, hsize, sg[s] + heuristic[nc // w, nc % w], s)
                if not sintol[best]:
                    best = hid[0]
            if reached:
                break

    n = 0
    s = best
    while s >= 0:
        n += 1
        s = spar[s]
    out = np.empty((n, 6))
    s = best
    for i in range(n - 1, -1, -1):
        out[i, 0], out[i, 1], out[i, 2] = sx[s], sy[s], sth[s]
        out[i, 3], out[i, 4], out[i, 5] = sv[s], sw[s], sstep[s] * dt
        s = spar[s]
    return out, reached, expansions


def pack_params(params: LatticeParams) -> tuple[np.ndarray, np.ndarray]:
    """The (float64, int64) parameter vectors ``lattice_astar`` reads."""
    f = np.array(
        [
            params.time_resolution_s,
            params.min_vel_x_mps,
            params.max_vel_x_mps,
            params.acceleration_x_mps2,
            params.min_vel_phi_radps,
            params.max_vel_phi_radps,
            params.acceleration_phi_radps2,
            params.time_cost_factor,
            params.step_cost_factor,
            params.rotation_cost_factor,
            params.environment_cost_factor,
            params.xy_goal_tolerance_m,
            params.yaw_goal_tolerance_rad,
        ],
        dtype=np.float64,
    )
    n_vx = num_velocity_levels(
        params.min_vel_x_mps,
        params.max_vel_x_mps,
        params.acceleration_x_mps2 * params.time_resolution_s,
    )
    n_vw = num_velocity_levels(
        params.min_vel_phi_radps,
        params.max_vel_phi_radps,
        params.acceleration_phi_radps2 * params.time_resolution_s,
    )
    i = np.array(
        [
            params.lethal_cost,
            params.n_time_steps,
            params.max_expansions,
            num_discrete_angles(params.acceleration_phi_radps2, params.time_resolution_s),
            n_vx,
            n_vw,
        ],
        dtype=np.int64,
    )
    return f, i


def densify(states: np.ndarray, time_resolution_s: float, sample_dt_s: float) -> np.ndarray:
    """(M, 3) x, y, t_s along the arcs between consecutive lattice states."""
    if states.shape[0] < 2:
        return states[:, [0, 1, 5]].copy()
    n_sub = max(int(round(time_resolution_s / sample_dt_s)), 1)
    tau = np.arange(n_sub) / n_sub * time_resolution_s  # (S,) time into each edge
    a, b = states[:-1], states[1:]
    v = 0.5 * (a[:, 3] + b[:, 3])[:, None]
    w = 0.5 * (a[:, 4] + b[:, 4])[:, None]
    th = a[:, 2][:, None]
    turning = np.abs(w) > 0.0
    w_safe = np.where(turning, w, 1.0)
    arc_x = v / w_safe * (-np.sin(th) + np.sin(th + w * tau))
    arc_y = v / w_safe * (np.cos(th) - np.cos(th + w * tau))
    x = a[:, 0][:, None] + np.where(turning, arc_x, v * np.cos(th) * tau)
    y = a[:, 1][:, None] + np.where(turning, arc_y, v * np.sin(th) * tau)
    t = a[:, 5][:, None] + tau
    dense = np.stack([x.ravel(), y.ravel(), t.ravel()], axis=1)
    return np.vstack([dense, states[-1:, [0, 1, 5]]])
