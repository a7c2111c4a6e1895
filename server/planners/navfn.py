"""navfn (NavfnROS, move_base's default global planner), planners.md §1.6.

``dijkstra_potential`` is navfn's own bucketed queue (``propNavFnDijkstra``), not a binary
heap: the current / next / overflow buffers, the threshold ``curT`` starting at 254 and raised
by ``priInc`` = 100, the ``pot + INVSQRT2·cost`` push test, the 10000-entry buffer cap, the
cycle limit ``max(nx·ny/20, nx + ny)`` and the stop as soon as the goal potential is finite.
The queue is a label-correcting scheme whose result depends on the processing order and the
early stop, so a binary heap would give (slightly) different potentials; replaying the same
queue with float32 potentials gives navfn's numbers to floating point.

Frames: ``(col, row)`` cells, ``costs[row, col]``. The wave starts at the robot (navfn's
swapped ``setGoal(start)``) and the path descends from the goal, as in NavfnROS.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np
from numba import njit

from server.planners.costmap import Costmap

COST_NEUTRAL = 50
COST_FACTOR = 0.8
COST_OBS = 254
POT_HIGH = 1.0e10
PRIORITYBUFSIZE = 10000
PRI_INC = 2 * COST_NEUTRAL
INVSQRT2 = 0.707106781
PATH_STEP = 0.5  # cells


def navfn_costs(
    cost_u8: np.ndarray,
    *,
    neutral: int = COST_NEUTRAL,
    factor: float = COST_FACTOR,
    allow_unknown: bool = True,
) -> np.ndarray:
    """``NavFn::setCostmap`` (isROS): < 253 -> int(neutral + factor·c) (<= 253), 255 -> 253
    with ``allow_unknown``, else 254 (never entered). uint8, same shape."""
    c = np.asarray(cost_u8).astype(np.int64)
    # navfn multiplies by a float COST_FACTOR and truncates to int.
    v = (np.float32(neutral) + np.float32(factor) * c.astype(np.float32)).astype(np.int64)
    v = np.minimum(v, COST_OBS - 1)
    out = np.where(c < 253, v, COST_OBS)
    if allow_unknown:
        out = np.where(c == 255, COST_OBS - 1, out)
    return out.astype(np.uint8)


def global_planner_costs(
    cost_u8: np.ndarray,
    *,
    neutral: int = 50,
    factor: float = 3.0,
    lethal: int = 253,
    allow_unknown: bool = True,
) -> np.ndarray:
    """global_planner ``DijkstraExpansion::getCost`` (CoHAN, §1.7) in navfn's convention.

    ``c < lethal - 1`` (or 255 with ``allow_unknown``) -> ``min(c·factor + neutral, lethal - 1)``;
    the rest is ``lethal`` there, which is never expanded, and is returned as 254 here so
    ``dijkstra_potential`` (which skips 254) treats it the same way.
    """
    c = np.asarray(cost_u8).astype(np.int64)
    v = np.minimum(c * factor + neutral, lethal - 1).astype(np.int64)
    ok = c < lethal - 1
    if allow_unknown:
        ok |= c == 255
        v = np.where(c == 255, lethal - 1, v)
    return np.where(ok, v, COST_OBS).astype(np.uint8)


@njit(cache=True)
def _propagate(costarr, start_n, goal_n, nx, ny, cycles):
    ns = nx * ny
    pot = np.full(ns, np.float32(POT_HIGH), dtype=np.float32)
    pending = np.zeros(ns, dtype=np.bool_)
    bufs = np.empty((3, PRIORITYBUFSIZE), dtype=np.int64)
    cur, nxt, over = 0, 1, 2
    cur_e = 0
    nxt_e = 0
    over_e = 0
    cur_t = np.float32(COST_OBS)
    pot[start_n] = np.float32(0.0)
    # initCost: push the four neighbours of the wave origin into the current buffer.
    for k in (start_n + 1, start_n - 1, start_n - nx, start_n + nx):
        if 0 <= k < ns and not pending[k] and costarr[k] < COST_OBS and cur_e < PRIORITYBUFSIZE:
            bufs[cur, cur_e] = k
            cur_e += 1
            pending[k] = True
    for _ in range(cycles):
        if cur_e == 0 and nxt_e == 0:
            break
        for i in range(cur_e):
            pending[bufs[cur, i]] = False
        for i in range(cur_e):
            n = bufs[cur, i]
            # updateCell(n)
            left = pot[n - 1]
            right = pot[n + 1]
            up = pot[n - nx]
            down = pot[n + nx]
            tc = left if left < right else right
            ta = up if up < down else down
            if costarr[n] < COST_OBS:
                hf = np.float32(costarr[n])
                dc = np.float32(tc - ta)
                if dc < 0:
                    dc = -dc
                    ta = tc
                if dc >= hf:
                    p = np.float32(ta + hf)
                else:
                    d = np.float64(dc / hf)
                    v = -0.2301 * d * d + 0.5307 * d + 0.7040
                    p = np.float32(ta + hf * v)
                if p < pot[n]:
                    pot[n] = p
                    nb0 = n - 1
                    nb1 = n + 1
                    nb2 = n - nx
                    nb3 = n + nx
                    which = nxt if p < cur_t else over
                    for k in (nb0, nb1, nb2, nb3):
                        le = np.float32(INVSQRT2 * np.float64(costarr[k]))
                        if pot[k] > p + le:
                            if 0 <= k < ns and not pending[k] and costarr[k] < COST_OBS:
                                if which == nxt and nxt_e < PRIORITYBUFSIZE:
                                    bufs[nxt, nxt_e] = k
                                    nxt_e += 1
                                    pending[k] = True
                                elif which == over and over_e < PRIORITYBUFSIZE:
                                    bufs[over, over_e] = k
                                    over_e += 1
                                    pending[k] = True
        # swap current <- next; when both empty, raise the threshold and take the overflow.
        cur_e = nxt_e
        nxt_e = 0
        cur, nxt = nxt, cur
        if cur_e == 0:
            cur_t = np.float32(cur_t + PRI_INC)
            cur_e = over_e
            over_e = 0
            cur, over = over, cur
        if pot[goal_n] < POT_HIGH:
            break
    return pot


def _prepare(costs: np.ndarray, start_cell) -> np.ndarray:
    """navfn's cost array: border forced to 254 and the robot cell cleared to neutral."""
    c = np.array(costs, dtype=np.uint8, copy=True)
    c[0, :] = c[-1, :] = c[:, 0] = c[:, -1] = COST_OBS
    col, row = int(start_cell[0]), int(start_cell[1])
    # clearRobotCell sets the ROS cell FREE, i.e. COST_NEUTRAL after setCostmap.
    if 0 < row < c.shape[0] - 1 and 0 < col < c.shape[1] - 1:
        c[row, col] = COST_NEUTRAL
    return c


def dijkstra_potential(
    costs: np.ndarray, start_cell, goal_cell, *, max_cycles: int | None = None
) -> np.ndarray:
    """(H, W) float32 navfn potential from ``start_cell`` (the robot, (col, row)).

    ``costs`` are navfn costs (``navfn_costs``); the border is forced to 254 and the start cell
    cleared here. Cells never reached keep ``POT_HIGH`` (1e10). The wave stops once
    ``goal_cell`` has a finite potential (navfn ``atStart``) or after ``max_cycles`` cycles
    (default navfn's ``max(nx·ny/20, nx + ny)``).
    """
    c = _prepare(costs, start_cell)
    ny, nx = c.shape
    s = int(start_cell[1]) * nx + int(start_cell[0])
    g = int(goal_cell[1]) * nx + int(goal_cell[0])
    cycles = max(nx * ny // 20, nx + ny) if max_cycles is None else int(max_cycles)
    pot = _propagate(c.ravel(), s, g, nx, ny, cycles)
    return pot.reshape(ny, nx)


@njit(cache=True)
def _grad(pot, n, nx, ns):
    """``NavFn::gradCell``: normalised (dx, dy) descent direction at cell n."""
    if n < nx or n > ns - nx:
        return 0.0, 0.0
    cv = pot[n]
    dx = np.float32(0.0)
    dy = np.float32(0.0)
    if cv >= POT_HIGH:
        if pot[n - 1] < POT_HIGH:
            dx = np.float32(-COST_OBS)
        elif pot[n + 1] < POT_HIGH:
            dx = np.float32(COST_OBS)
        if pot[n - nx] < POT_HIGH:
            dy = np.float32(-COST_OBS)
        elif pot[n + nx] < POT_HIGH:
            dy = np.float32(COST_OBS)
    else:
        if pot[n - 1] < POT_HIGH:
            dx += pot[n - 1] - cv
        if pot[n + 1] < POT_HIGH:
            dx += cv - pot[n + 1]
        if pot[n - nx] < POT_HIGH:
            dy += pot[n - nx] - cv
        if pot[n + nx] < POT_HIGH:
            dy += cv - pot[n + nx]
    norm = np.float32(np.hypot(dx, dy))
    if norm > 0:
        inv = np.float32(1.0 / norm)
        return np.float32(inv * dx), np.float32(inv * dy)
    return 0.0, 0.0


@njit(cache=True)
def _int_pot(v):
    # navfn stores the 8-neighbour minimum in an int; 1e10 does not fit (x86 gives INT_MIN).
    return np.int64(v) if v < 2147483647.0 else np.int64(-2147483648)


@njit(cache=True)
def _calc_path(pot, nx, ny, from_n, to_n, max_steps):
    """``NavFn::calcPath`` from cell ``from_n`` down to the wave origin ``to_n``."""
    ns = nx * ny
    px = np.empty(max_steps + 1, dtype=np.float32)
    py = np.empty(max_steps + 1, dtype=np.float32)
    npath = 0
    stc = from_n
    dx = np.float32(0.0)
    dy = np.float32(0.0)
    for _ in range(max_steps):
        near = stc + int(np.round(dx)) + int(nx * np.round(dy))
        near = max(0, min(ns - 1, near))
        if pot[near] < COST_NEUTRAL:
            px[npath] = np.float32(to_n % nx)
            py[npath] = np.float32(to_n // nx)
            return px[: npath + 1], py[: npath + 1]
        if stc < nx or stc > ns - nx:
            return px[:0], py[:0]
        px[npath] = np.float32(stc % nx + dx)
        py[npath] = np.float32(stc // nx + dy)
        npath += 1
        osc = npath > 2 and px[npath - 1] == px[npath - 3] and py[npath - 1] == py[npath - 3]
        stcnx = stc + nx
        stcpx = stc - nx
        near_high = (
            pot[stc] >= POT_HIGH
            or pot[stc + 1] >= POT_HIGH
            or pot[stc - 1] >= POT_HIGH
            or pot[stcnx] >= POT_HIGH
            or pot[stcnx + 1] >= POT_HIGH
            or pot[stcnx - 1] >= POT_HIGH
            or pot[stcpx] >= POT_HIGH
            or pot[stcpx + 1] >= POT_HIGH
            or pot[stcpx - 1] >= POT_HIGH
        )
        if near_high or osc:
            # Move to the lowest of the 8 neighbours and reset the offset.
            minc = stc
            minp = _int_pot(pot[stc])
            for st in (stcpx - 1, stcpx, stcpx + 1, stc - 1, stc + 1, stcnx - 1, stcnx, stcnx + 1):
                if pot[st] < minp:
                    minp = _int_pot(pot[st])
                    minc = st
            stc = minc
            dx = np.float32(0.0)
            dy = np.float32(0.0)
            if pot[stc] >= POT_HIGH:
                return px[:0], py[:0]
        else:
            g0x, g0y = _grad(pot, stc, nx, ns)
            g1x, g1y = _grad(pot, stc + 1, nx, ns)
            g2x, g2y = _grad(pot, stcnx, nx, ns)
            g3x, g3y = _grad(pot, stcnx + 1, nx, ns)
            x1 = np.float32((1.0 - dx) * g0x + dx * g1x)
            x2 = np.float32((1.0 - dx) * g2x + dx * g3x)
            x = np.float32((1.0 - dy) * x1 + dy * x2)
            y1 = np.float32((1.0 - dx) * g0y + dx * g1y)
            y2 = np.float32((1.0 - dx) * g2y + dx * g3y)
            y = np.float32((1.0 - dy) * y1 + dy * y2)
            if x == 0.0 and y == 0.0:
                return px[:0], py[:0]
            ss = np.float32(PATH_STEP / np.hypot(x, y))
            dx = np.float32(dx + x * ss)
            dy = np.float32(dy + y * ss)
            if dx > 1.0:
                stc += 1
                dx = np.float32(dx - 1.0)
            if dx < -1.0:
                stc -= 1
                dx = np.float32(dx + 1.0)
            if dy > 1.0:
                stc += nx
                dy = np.float32(dy - 1.0)
            if dy < -1.0:
                stc -= nx
                dy = np.float32(dy + 1.0)
    return px[:0], py[:0]


def gradient_path(
    potential: np.ndarray, costs: np.ndarray, start_cell, goal_cell, *, max_steps: int | None = None
) -> np.ndarray:
    """(N, 2) float (col, row) path start -> goal by navfn gradient descent (0.5-cell steps).

    Descends from ``goal_cell`` to the wave origin ``start_cell`` and is returned reversed
    (start first, as NavfnROS publishes it); the first point is the start cell, the last the
    goal cell. Empty (0, 2) when descent fails. ``max_steps`` defaults to 4·max(nx, ny):
    NavfnROS passes 4·nx of its (square, 40 m) costmap; our windows are elongated, so the
    larger side keeps the same headroom.
    """
    pot = np.ascontiguousarray(potential, dtype=np.float32)
    if np.shape(costs) != pot.shape:
        msg = f"costs shape {np.shape(costs)} != potential shape {pot.shape}"
        raise ValueError(msg)
    ny, nx = pot.shape
    steps = 4 * max(nx, ny) if max_steps is None else int(max_steps)
    g = int(goal_cell[1]) * nx + int(goal_cell[0])
    s = int(start_cell[1]) * nx + int(start_cell[0])
    if pot.ravel()[g] >= POT_HIGH:
        return np.zeros((0, 2))
    px, py = _calc_path(pot.ravel(), nx, ny, g, s, steps)
    return np.column_stack([px, py]).astype(np.float64)[::-1].copy()


def plan_on_costmap(
    costmap: Costmap,
    goal_robot: np.ndarray,
    *,
    costs_fn: Callable[[np.ndarray], np.ndarray] = navfn_costs,
) -> np.ndarray | None:
    """NavfnROS::makePlan, tolerance 0: (N, 2) robot-frame path (0, 0) -> goal, or None.

    None when the goal lies outside the grid or its potential stays infinite (lethal or
    inscribed goal cell, or no route). See ``plan_with_potential``.
    """
    out = plan_with_potential(costmap, goal_robot, costs_fn=costs_fn)
    return None if out is None else out[0]


def plan_with_potential(
    costmap: Costmap,
    goal_robot: np.ndarray,
    *,
    costs_fn: Callable[[np.ndarray], np.ndarray] = navfn_costs,
    start_robot: np.ndarray | None = None,
) -> tuple[np.ndarray, np.ndarray] | None:
    """((N, 2) robot-frame path start -> goal, (H, W) potential), or None on failure.

    World points use navfn's ``ox + x·res`` (no half-cell offset, unlike ``mapToWorld``; on our
    grid-aligned windows the robot cell corner is exactly (0, 0)); the exact goal is appended,
    as NavfnROS appends the goal pose.
    """
    start = np.zeros(2) if start_robot is None else np.asarray(start_robot, dtype=np.float64)
    goal = np.asarray(goal_robot, dtype=np.float64)
    cells = costmap.world_to_cell(np.vstack([start, goal]))
    if not costmap.contains(cells).all():
        return None
    costs = costs_fn(costmap.cost)
    pot = dijkstra_potential(costs, cells[0], cells[1])
    path_cells = gradient_path(pot, costs, cells[0], cells[1])
    if path_cells.shape[0] == 0:
        return None
    xy = np.asarray(costmap.origin_xy_robot) + path_cells * costmap.resolution_m
    return np.vstack([xy, goal[None, :]]), pot


def no_plan_reason(
    costmap: Costmap,
    goal_robot: np.ndarray,
    *,
    costs_fn: Callable[[np.ndarray], np.ndarray] = navfn_costs,
    start_robot: np.ndarray | None = None,
) -> str:
    """Why ``plan_with_potential`` returned None, in words (a failed ``PlanResult.reason``)."""
    start = np.zeros(2) if start_robot is None else np.asarray(start_robot, dtype=np.float64)
    goal = np.asarray(goal_robot, dtype=np.float64)
    h, w = costmap.cost.shape
    for what, xy in (("start", start), ("goal", goal)):
        cell = costmap.world_to_cell(xy)
        if not costmap.contains(cell).all():
            return f"the {what} ({xy[0]:.2f}, {xy[1]:.2f}) m lies outside the costmap window"
    col, row = costmap.world_to_cell(goal)[0]
    raw = int(costmap.cost[row, col])
    if costs_fn(costmap.cost[row : row + 1, col : col + 1])[0, 0] >= COST_OBS:
        return (
            f"the goal cell is an obstacle to the planner (costmap cost {raw}: at or above its "
            "lethal threshold, or unknown)"
        )
    if row in (0, h - 1) or col in (0, w - 1):
        return "the goal cell lies on the costmap border, which navfn never expands"
    return (
        "no route from the robot to the goal: every way crosses lethal or inscribed cells "
        "(or navfn's cycle limit ran out first)"
    )
