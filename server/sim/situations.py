"""Scripted social situations placed along a bag's route, and their SCAND tags.

A situation is a stretch of the lane ``[s_start_m, s_end_m]`` plus the pedestrians that make
it happen. Pedestrians are triggered by the robot's progress along the lane (not by clock
time), so encounters happen where intended however long the robot waits elsewhere. Between
situations the robot drives ``open_sidewalk`` stretches with nobody scripted around.

What each situation stages (``lc`` = lateral position relative to the walkway centreline,
positive left of the robot's direction of travel):

- ``frontal_approach``: one walker comes head-on near the centreline, slightly on the robot's
  side, so the robot must move right and slow to keep its clearance.
- ``intersection``: at a straight-through crossing, one or two walkers cross on the
  perpendicular walkway timed to reach the robot's lane with it; the robot yields. At a
  T-junction (a lab corridor along the outer wall) they come out of the side corridor, cross
  and turn towards the robot on its left.
- ``with_traffic``: a few walkers ahead, spread across the walkway, going the robot's way a
  little slower; the robot follows instead of weaving through them.
- ``against_traffic``: a stream of walkers on the left half coming towards the robot.
- ``overtaking``: one slow walker in the robot's lane on a wide sidewalk; the robot passes on
  the left with clearance and returns to its lane.
- ``narrow_doorway``: a doorway (gap in a wall across the walkway); usually someone comes
  through from the far side, so the robot pulls right and waits before going through.
- ``crossing_stationary_queue``: a line of standing people across the walkway from its right
  edge; the robot goes around the end of the line rather than between people.
- ``passing_conversational_groups``: one or two standing groups of 2–4 facing each other;
  the robot passes them widely.
- ``large_crowd``: a dozen or more walkers in both directions plus a few crossing.
- ``blind_corner``: a turn around a building/room corner with someone coming round it
  towards the robot; the robot slows, takes the corner wide and gives way.

Walkers' straight paths never leave the walkway network: in the lab the grid is closed by an
outer wall, so paths are cut where the corridors end (a walker sent behind a wall would push
against it for ever, and the robot would wait for it).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from server.sim.config import RobotSpec
from server.sim.route import Lane, Route, RouteFeature
from server.sim.scene import Node, Scene
from server.sim.social_force import PedestrianScript

OPEN = "open_sidewalk"

SCAND_TAGS: dict[str, str] = {
    "frontal_approach": "Sidewalk",
    "intersection": "Sidewalk",
    "with_traffic": "With Traffic",
    "against_traffic": "Against Traffic",
    "overtaking": "Overtaking",
    "narrow_doorway": "Narrow Doorway",
    "crossing_stationary_queue": "Crossing Stationary Queue",
    "passing_conversational_groups": "Passing Conversational Groups",
    "large_crowd": "Navigating Through Large Crowds",
    "blind_corner": "Blind Corner",
    OPEN: "Sidewalk",
}

# Order of SCAND's label list, used to sort a bag's tags.
TAG_ORDER = [
    "Against Traffic",
    "With Traffic",
    "Street Crossing",
    "Overtaking",
    "Sidewalk",
    "Passing Conversational Groups",
    "Blind Corner",
    "Narrow Doorway",
    "Crossing Stationary Queue",
    "Navigating Through Large Crowds",
]

MID_CAMPUS = (
    "frontal_approach",
    "with_traffic",
    "against_traffic",
    "overtaking",
    "crossing_stationary_queue",
    "passing_conversational_groups",
    "large_crowd",
)
MID_LAB = ("frontal_approach", "with_traffic", "against_traffic")

# Region extent around the anchor: (metres before, metres after).
EXTENT_M: dict[str, tuple[float, float]] = {
    "frontal_approach": (14.0, 6.0),
    "intersection": (12.0, 5.0),
    "with_traffic": (6.0, 30.0),
    "against_traffic": (12.0, 12.0),
    "overtaking": (4.0, 24.0),
    "narrow_doorway": (10.0, 5.0),
    "crossing_stationary_queue": (12.0, 6.0),
    "passing_conversational_groups": (12.0, 12.0),
    "large_crowd": (6.0, 26.0),
    "blind_corner": (12.0, 8.0),
}

PERSON_R_M = (0.22, 0.28)
CLEARANCE_STATIC_M = 1.2  # what the demonstrator keeps from standing people (see demonstrator)


@dataclass(frozen=True)
class SituationPlan:
    name: str
    s_start_m: float
    s_anchor_m: float
    s_end_m: float


class _Stager:
    """Builds pedestrian scripts with consistent ids and lane-relative placement."""

    def __init__(
        self, lane: Lane, rng: np.random.Generator, robot: RobotSpec, scene: Scene | None = None
    ) -> None:
        self.lane, self.rng, self.robot, self.scene = lane, rng, robot, scene
        self.scripts: list[PedestrianScript] = []
        self.v_exp = 0.9 * robot.v_cruise_mps  # expected robot speed for timing encounters

    def xy(self, s: float, lc: float) -> tuple[float, float]:
        """Point at lane position s, ``lc`` metres left of the walkway centreline."""
        s = float(np.clip(s, 0.0, self.lane.length_m))
        k = int(self.lane.index(s))
        p = self.lane.point(s, lc + float(self.lane.centre_offset_m[k]))
        return float(p[0]), float(p[1])

    def xy_lane(self, s: float, l_m: float) -> tuple[float, float]:
        """Point at lane position s, ``l_m`` metres left of the lane itself."""
        p = self.lane.point(float(np.clip(s, 0.0, self.lane.length_m)), l_m)
        return float(p[0]), float(p[1])

    def exit_xy(self, s: float, side: int) -> tuple[float, float]:
        """Where a walker leaves the walkway (a building door or the lawn) on ``side`` (±1)."""
        b_left, b_right = self.bounds(s)
        return self.xy_lane(s, b_left - 0.4 if side > 0 else -(b_right - 0.4))

    def path(self, s0: float, s1: float, lc: float, step: float = 3.0) -> list[tuple[float, float]]:
        """Waypoints following the lane from s0 to s1 (either direction) at offset lc."""
        n = max(2, int(abs(s1 - s0) / step) + 1)
        return [self.xy(s, lc) for s in np.linspace(s0, s1, n)[1:]]

    def bounds(self, s: float) -> tuple[float, float]:
        k = int(self.lane.index(s))
        return float(self.lane.bound_left_m[k]), float(self.lane.bound_right_m[k])

    def half_width(self, s: float) -> float:
        return float(self.lane.width_m[int(self.lane.index(s))]) / 2

    def radius(self) -> float:
        return float(self.rng.uniform(*PERSON_R_M))

    def add(self, sit: int, start, waypoints, speed, trigger, standing=False, leave=np.inf):
        self.scripts.append(
            PedestrianScript(
                pid=len(self.scripts) + 1,
                situation=sit,
                start_xy=start,
                waypoints=waypoints,
                speed_mps=float(speed),
                radius_m=self.radius(),
                trigger_s_m=float(trigger),
                standing=standing,
                leave_s_m=float(leave),
            )
        )

    def reach(self, node: Node, d) -> float:
        """How far one can walk straight from ``node`` along grid direction ``d`` on walkways.

        Off the grid a campus walker steps onto open ground (no limit); a lab one meets the
        outer wall. Without a scene there is no limit either.
        """
        scene = self.scene
        if scene is None:
            return np.inf
        step = (int(round(d[0])), int(round(d[1])))
        reach, cur = 0.0, node
        while True:
            nxt = (cur[0] + step[0], cur[1] + step[1])
            if not (0 <= nxt[0] < scene.nx and 0 <= nxt[1] < scene.ny):
                return reach if scene.family == "lab" else np.inf
            reach += float(np.hypot(*(scene.node_xy(nxt) - scene.node_xy(cur))))
            cur = nxt

    def walker_speed(self) -> float:
        return float(np.clip(self.rng.normal(1.3, 0.15), 1.0, 1.6))


def plan_situations(
    route: Route,
    family: str,
    rng: np.random.Generator,
    robot: RobotSpec,
    scene: Scene | None = None,
) -> tuple[list[SituationPlan], list[PedestrianScript]]:
    """Place situations along the lane and script their pedestrians.

    ``scene`` (the route's) bounds walkers' paths to the walkways that exist; always pass it
    for the lab, whose corridors end at an outer wall.
    """
    lane = route.lane
    st = _Stager(lane, rng, robot, scene)
    deck = list(MID_CAMPUS if family == "campus" else MID_LAB)
    rng.shuffle(deck)
    deck_k = 0
    usable: list[tuple[RouteFeature, str]] = []
    for f in route.features:
        draw = rng.random()
        if f.kind == "gate":
            usable.append((f, "narrow_doorway"))
        elif f.turn == 0 and draw < 0.6:
            usable.append((f, "intersection"))
        elif f.turn != 0 and f.blind and draw < 0.85:
            usable.append((f, "blind_corner"))
    gates_s = np.array([f.s_m for f in route.features if f.kind == "gate"])
    plans: list[SituationPlan] = []
    s_cur = float(rng.uniform(8.0, 15.0))
    end_limit = lane.length_m - 35.0
    while s_cur < end_limit:
        nxt = next(((f, n) for f, n in usable if f.s_m - EXTENT_M[n][0] >= s_cur - 4.0), None)
        # Room for a mid-walkway situation before the next feature (doorway, crossing, corner).
        room = nxt[0].s_m - EXTENT_M[nxt[1]][0] - s_cur - 8.0 if nxt else np.inf
        placed = None
        for _ in range(len(deck)):
            name = deck[deck_k % len(deck)]
            pre, post = EXTENT_M[name]
            s_a = s_cur + pre
            if pre + post > room:
                deck_k += 1
                continue
            hits_gate = len(gates_s) and np.any((gates_s > s_cur - 4) & (gates_s < s_a + post + 4))
            if not hits_gate and _stage_mid(st, len(plans), name, s_a, family):
                placed = SituationPlan(name, s_cur, s_a, s_a + post)
                deck_k += 1
                break
            deck_k += 1
        if placed is None and nxt is not None and room < 40.0:
            f, name = nxt
            pre, post = EXTENT_M[name]
            placed = SituationPlan(name, max(s_cur, f.s_m - pre), f.s_m, f.s_m + post)
            usable.remove(nxt)
            _stage_feature(st, len(plans), placed, f, family)
        if placed is None:  # nothing fits here (e.g. just before a doorway): move on a little
            s_cur += 6.0
            continue
        plans.append(placed)
        s_cur = placed.s_end_m + float(rng.uniform(8.0, 20.0))
    return plans, st.scripts


def _stage_feature(st: _Stager, sit: int, plan: SituationPlan, f: RouteFeature, family: str):
    rng = st.rng
    s_a = plan.s_anchor_m
    if plan.name == "narrow_doorway":
        if rng.random() < 0.25:
            return  # an empty doorway: the robot just threads it
        n = 1 if rng.random() < 0.7 else 2
        lc_after = 0.5 if family == "campus" else 0.45
        for k in range(n):
            v = st.walker_speed() * 0.9
            d0 = 9.0 + 1.6 * k
            wps = [st.xy(s_a + 1.2, 0.0), st.xy(s_a - 1.2, 0.0), st.xy(s_a - 4.0, lc_after)]
            wps += st.path(s_a - 4.0, s_a - 24.0, lc_after)
            trigger = s_a - 4.0 - st.v_exp * (9.0 / v)
            st.add(sit, st.xy(s_a + d0, float(rng.uniform(-0.3, 0.3))), wps, v, trigger)
    elif plan.name == "intersection":
        assert f.node is not None, "an intersection feature sits on a graph node"
        node = np.asarray(f.centre_xy)
        d_in = np.asarray(f.dir_in, dtype=float)
        perp = np.array([-d_in[1], d_in[0]]) * (1 if rng.random() < 0.5 else -1)
        reach_in, reach_out = st.reach(f.node, -perp), st.reach(f.node, perp)
        if reach_in < 6.0 <= reach_out:  # T-junction: come out of the side that exists
            perp, reach_in, reach_out = -perp, reach_out, reach_in
        n = 1 if rng.random() < 0.6 else 2
        for k in range(n):
            v = st.walker_speed()
            dist = min(float(rng.uniform(11.0, 15.0)) + 1.3 * k, reach_in - 0.8)
            side = float(rng.uniform(-0.5, 0.5))
            along = d_in * side
            start = node - perp * dist + along
            if reach_out >= 6.0:
                far = min(24.0, reach_out - 0.8)
                wps = [
                    tuple(node + along),
                    tuple(node + perp * min(12.0, far) + along),
                    tuple(node + perp * far + along),
                ]
            else:  # no way on: turn towards the robot, keeping to its left half, and pass it
                lc = 0.45 * st.half_width(s_a)
                wps = [st.xy(s_a, lc)] + st.path(s_a, s_a - 22.0, lc)
            trigger = s_a - 3.0 - st.v_exp * (dist / v)
            st.add(
                sit,
                (float(start[0]), float(start[1])),
                [(float(x), float(y)) for x, y in wps],
                v,
                trigger,
            )
    elif plan.name == "blind_corner":
        assert f.node is not None, "a blind corner sits on a graph node"
        node = np.asarray(f.centre_xy)
        d_in = np.asarray(f.dir_in, dtype=float)
        d_out = np.asarray(f.dir_out, dtype=float)
        v = st.walker_speed() * 0.95
        dist = min(float(rng.uniform(10.0, 13.0)), st.reach(f.node, d_out) - 0.8)
        lat = float(rng.uniform(-0.3, 0.3))
        right_out = np.array([d_out[1], -d_out[0]])
        start = node + d_out * dist + right_out * lat
        back = min(24.0, st.reach(f.node, -d_in) - 0.8)
        wps = [node + right_out * lat * 0.5, node - d_in * min(6.0, back), node - d_in * back]
        trigger = s_a - 4.5 - 0.6 * st.v_exp * (dist / v)
        st.add(
            sit,
            (float(start[0]), float(start[1])),
            [(float(p[0]), float(p[1])) for p in wps],
            v,
            trigger,
        )


def _stage_mid(st: _Stager, sit: int, name: str, s_a: float, family: str) -> bool:
    """Script a mid-walkway situation anchored at s_a; False if it does not fit here."""
    rng, robot = st.rng, st.robot
    hw = st.half_width(s_a)
    if name == "frontal_approach":
        v = st.walker_speed()
        lc = float(rng.uniform(-0.35, 0.1)) if family == "campus" else float(rng.uniform(-0.2, 0.2))
        d0 = 14.0
        trigger = s_a - st.v_exp * (d0 / v)
        st.add(sit, st.xy(s_a + d0, lc), st.path(s_a + d0, s_a - 26.0, lc), v, trigger)
        return True
    if name == "against_traffic":
        n = int(rng.integers(4, 7)) if family == "campus" else int(rng.integers(2, 4))
        v_stream = st.walker_speed()
        trigger = s_a - st.v_exp * (14.0 / v_stream)
        gap = 0.0
        for _ in range(n):
            lc = float(rng.uniform(0.05, max(0.1, hw - 0.35)))
            d0 = 14.0 + gap
            st.add(
                sit,
                st.xy(s_a + d0, lc),
                st.path(s_a + d0, s_a - 26.0 - gap, lc),
                v_stream * float(rng.uniform(0.92, 1.08)),
                trigger,
            )
            gap += float(rng.uniform(1.5, 3.0))
        return True
    if name == "with_traffic":
        n = int(rng.integers(3, 6)) if family == "campus" else int(rng.integers(2, 4))
        lcs = np.linspace(-(hw - 0.35), hw - 0.35, n) + rng.uniform(-0.1, 0.1, n)
        v = float(rng.uniform(0.8, 0.95)) * min(1.0, robot.v_cruise_mps / 1.3)
        for k in range(n):
            d0 = float(rng.uniform(1.0, 5.0))
            wps = st.path(s_a + d0, s_a + 30.0, float(lcs[k]))
            wps.append(st.exit_xy(s_a + 31.0, 1 if k % 2 else -1))
            st.add(
                sit,
                st.xy(s_a + d0, float(lcs[k])),
                wps,
                v * float(rng.uniform(0.97, 1.03)),
                s_a - 5.0,
            )
        return True
    if name == "overtaking":
        if family != "campus" or hw * 2 < 3.0:
            return False
        v = float(rng.uniform(0.5, 0.7))
        k = int(st.lane.index(s_a))
        lc = -float(st.lane.centre_offset_m[k]) + float(rng.uniform(-0.1, 0.1))
        wps = st.path(s_a + 3.0, s_a + 22.0, lc) + [st.exit_xy(s_a + 23.0, -1)]
        st.add(sit, st.xy(s_a + 3.0, lc), wps, v, s_a - 10.0)
        return True
    if name == "crossing_stationary_queue":
        k = int(st.lane.index(s_a))
        off = float(st.lane.centre_offset_m[k])
        b_left, b_right = st.bounds(s_a)
        l_head = -(b_right - 0.35)
        l_end_max = b_left - 2 * robot.radius_m - 0.45 - 1.0
        spacing = float(rng.uniform(0.85, 1.05))
        n = int(np.floor((l_end_max - l_head) / spacing)) + 1
        if n < 3:
            return False
        n = min(n, 8)
        for q in range(n):
            jitter = float(rng.uniform(-0.08, 0.08))
            st.add(
                sit,
                st.xy(s_a + jitter, l_head + q * spacing - off),
                [],
                0.0,
                s_a - 35.0,
                standing=True,
                leave=s_a + 25.0,
            )
        return True
    if name == "passing_conversational_groups":
        n_groups = 1 if rng.random() < 0.5 else 2
        placed = 0
        for g in range(n_groups):
            s_g = s_a + g * float(rng.uniform(6.0, 9.0))
            k = int(st.lane.index(s_g))
            off = float(st.lane.centre_offset_m[k])
            b_left, b_right = st.bounds(s_g)
            members = int(rng.integers(2, 5))
            ring_r = 0.4 if members == 2 else float(rng.uniform(0.45, 0.6))
            l_max = b_left - 2 * robot.radius_m - ring_r - 0.3 - CLEARANCE_STATIC_M - 0.2
            l_min = -(b_right - ring_r - 0.35)
            if l_max < l_min:
                continue
            l_g = float(np.clip(rng.uniform(-0.2, 0.3), l_min, l_max))
            centre = np.asarray(st.xy(s_g, l_g - off))
            phase = float(rng.uniform(0, 2 * np.pi))
            for m in range(members):
                a = phase + 2 * np.pi * m / members
                p = centre + ring_r * np.array([np.cos(a), np.sin(a)])
                st.add(
                    sit,
                    (float(p[0]), float(p[1])),
                    [],
                    0.0,
                    s_a - 35.0,
                    standing=True,
                    leave=s_g + 25.0,
                )
            placed += 1
        return placed > 0
    if name == "large_crowd":
        if family != "campus":
            return False
        n = int(rng.integers(12, 19))
        for q in range(n):
            v = st.walker_speed()
            kind = q % 3
            lc = float(rng.uniform(-(hw - 0.3), hw - 0.3))
            if kind == 0 or kind == 1 and q > n - 3:  # oncoming
                d0 = float(rng.uniform(8.0, 30.0))
                st.add(sit, st.xy(s_a + d0, lc), st.path(s_a + d0, s_a - 25.0, lc), v, s_a - 8.0)
            elif kind == 1:  # same way, slower
                d0 = float(rng.uniform(1.0, 12.0))
                wps = st.path(s_a + d0, s_a + 28.0, lc) + [st.exit_xy(s_a + 29.0, -1)]
                st.add(sit, st.xy(s_a + d0, lc), wps, v * 0.7, s_a - 8.0)
            else:  # crossing the walkway from lawn to lawn
                d0 = float(rng.uniform(6.0, 22.0))
                side = 1 if rng.random() < 0.5 else -1
                st.add(
                    sit,
                    st.exit_xy(s_a + d0, side),
                    [st.xy(s_a + d0 + 1.0, 0.0), st.exit_xy(s_a + d0 + 2.0, -side)],
                    v * 0.9,
                    s_a - 2.0 + d0 * 0.4,
                )
        return True
    raise ValueError(f"unknown situation {name!r}")
