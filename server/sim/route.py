"""A bag's route through the scene and the lane the demonstrator follows.

The route is a walk over the walkway grid (no U-turns, unvisited walkways preferred). The lane
is hand-authored from it the way a tele-operator drives: offset to the right of the walkway
centreline, funnelling onto the centreline through doorways, then smoothed so corners are
round. It is *not* a planned path: nothing here searches for a shortest way.

Lane coordinates: ``s_m`` = arc length along the lane, ``l_m`` = lateral offset, positive to
the left of the lane direction.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from server.sim.geometry import (
    cast_rays_circles_multi,
    cast_rays_segments_multi,
    moving_average,
    resample_polyline,
)
from server.sim.scene import Gate, Node, Scene

LANE_STEP_M = 0.1
DOOR_FLAT_M = 1.5  # lane runs on the centreline this far either side of a doorway
DOOR_RAMP_M = 4.5  # and returns to its right-hand offset over this distance


def lane_offset_m(width_m: float) -> float:
    """How far right of the centreline a careful driver keeps on a walkway this wide."""
    return float(np.clip(0.23 * width_m, 0.3, 0.8))


@dataclass(frozen=True)
class RouteFeature:
    """Something on the route the situations and the demonstrator care about."""

    kind: str  # "node" | "gate"
    s_m: float  # position along the lane
    node: Node | None
    turn: int  # +1 left, -1 right, 0 straight (nodes only)
    blind: bool  # the inner corner of a turn is hidden behind a building/room
    dir_in: tuple[float, float]
    dir_out: tuple[float, float]
    centre_xy: tuple[float, float]  # node position or doorway centre
    gate: Gate | None = None


@dataclass(frozen=True)
class Lane:
    """The lane polyline sampled every ``LANE_STEP_M`` with per-sample attributes."""

    xy: np.ndarray  # (N, 2) world/odom frame
    s_m: np.ndarray  # (N,)
    tangent: np.ndarray  # (N, 2) unit
    left: np.ndarray  # (N, 2) unit, tangent rotated +90°
    centre_offset_m: np.ndarray  # (N,) lane is this far right of the walkway centreline
    width_m: np.ndarray  # (N,) walkway width
    bound_left_m: np.ndarray  # (N,) free lateral room to the left (obstacle or lawn limit)
    bound_right_m: np.ndarray  # (N,) free lateral room to the right (positive metres)

    @property
    def length_m(self) -> float:
        return float(self.s_m[-1])

    def index(self, s_m: float | np.ndarray) -> np.ndarray | int:
        if isinstance(s_m, float | int):  # scalar fast path: this is called a lot
            return min(max(int(round(s_m / LANE_STEP_M)), 0), len(self.s_m) - 1)
        return np.clip(np.rint(np.asarray(s_m) / LANE_STEP_M).astype(int), 0, len(self.s_m) - 1)

    def point(self, s_m: float, l_m: float = 0.0) -> np.ndarray:
        k = int(self.index(float(s_m)))
        return self.xy[k] + self.left[k] * l_m

    def project(
        self, xy: np.ndarray, s_hint_m: float, back_m: float = 3.0, ahead_m: float = 6.0
    ) -> tuple[np.ndarray, np.ndarray]:
        """Lane coordinates (s, l) of points (P, 2) searched near ``s_hint_m``."""
        lo = int(self.index(s_hint_m - back_m))
        hi = int(self.index(s_hint_m + ahead_m)) + 1
        seg = self.xy[lo:hi]
        d2 = ((xy[:, None, :] - seg[None, :, :]) ** 2).sum(axis=2)
        k = lo + np.argmin(d2, axis=1)
        rel = xy - self.xy[k]
        s = self.s_m[k] + np.einsum("ij,ij->i", rel, self.tangent[k])
        l_m = np.einsum("ij,ij->i", rel, self.left[k])
        return s, l_m


@dataclass(frozen=True)
class Route:
    nodes: tuple[Node, ...]
    lane: Lane
    features: tuple[RouteFeature, ...]


def _neighbours(scene: Scene, n: Node) -> list[Node]:
    i, j = n
    cand = [(i + 1, j), (i - 1, j), (i, j + 1), (i, j - 1)]
    return [c for c in cand if 0 <= c[0] < scene.nx and 0 <= c[1] < scene.ny]


def _edge(a: Node, b: Node) -> tuple[Node, Node]:
    return (a, b) if a <= b else (b, a)


def plan_route_nodes(scene: Scene, rng: np.random.Generator, length_m: float) -> list[Node]:
    """A random walk over the walkway grid at least ``length_m`` long."""
    start = (int(rng.integers(1, scene.nx - 1)), int(rng.integers(1, scene.ny - 1)))
    nodes = [start]
    nodes.append(_neighbours(scene, start)[int(rng.integers(0, 4))])
    visited = {_edge(nodes[0], nodes[1])}
    total = float(np.hypot(*(scene.node_xy(nodes[1]) - scene.node_xy(nodes[0]))))
    while total < length_m:
        prev, cur = nodes[-2], nodes[-1]
        heading = np.subtract(cur, prev)
        options = [n for n in _neighbours(scene, cur) if n != prev]
        weights = []
        for n in options:
            w = 0.5 if tuple(np.subtract(n, cur)) == tuple(heading) else 0.25
            if _edge(cur, n) in visited:
                w *= 0.15
            weights.append(w)
        p = np.asarray(weights) / sum(weights)
        nxt = options[int(rng.choice(len(options), p=p))]
        visited.add(_edge(cur, nxt))
        total += float(np.hypot(*(scene.node_xy(nxt) - scene.node_xy(cur))))
        nodes.append(nxt)
    return nodes


def build_route(scene: Scene, rng: np.random.Generator, length_m: float) -> Route:
    nodes = plan_route_nodes(scene, rng, length_m)
    return route_from_nodes(scene, nodes)


def route_from_nodes(scene: Scene, nodes: list[Node]) -> Route:
    """Lane vertices from the node walk, then resampling, smoothing and free-room bounds."""
    gates_by_edge = {g.edge: g for g in scene.gates}
    verts: list[np.ndarray] = []
    offs: list[float] = []
    widths: list[float] = []
    pending: list[tuple[str, int, float, Gate | None]] = []  # (kind, vertex idx, dist, gate)
    legs = list(zip(nodes[:-1], nodes[1:], strict=True))
    for k, (a, b) in enumerate(legs):
        pa, pb = scene.node_xy(a), scene.node_xy(b)
        d = (pb - pa) / np.linalg.norm(pb - pa)
        right = np.array([d[1], -d[0]])
        w = scene.walkway_width_m(a, b)
        o = lane_offset_m(w)
        if k == 0:
            verts.append(pa + right * o)
            offs.append(o)
            widths.append(w)
        gate = gates_by_edge.get(_edge(a, b))
        if gate is not None:
            g_dist = float(np.dot(np.asarray(gate.centre_xy) - pa, d))
            for dist, off in (
                (g_dist - DOOR_FLAT_M - DOOR_RAMP_M, o),
                (g_dist - DOOR_FLAT_M, 0.0),
                (g_dist + DOOR_FLAT_M, 0.0),
                (g_dist + DOOR_FLAT_M + DOOR_RAMP_M, o),
            ):
                verts.append(pa + d * dist + right * off)
                offs.append(off)
                widths.append(w)
            pending.append(("gate", len(verts) - 3, 0.0, gate))
        if k + 1 < len(legs):
            pc = scene.node_xy(legs[k + 1][1])
            d2 = (pc - pb) / np.linalg.norm(pc - pb)
            right2 = np.array([d2[1], -d2[0]])
            o2 = lane_offset_m(scene.walkway_width_m(b, legs[k + 1][1]))
            if np.allclose(d, d2):
                corner = pb + right * o
            elif d[0] * d2[1] - d[1] * d2[0] > 0:
                # Left turn: on an empty walkway people cut across the crossing, not round it.
                corner = pb.copy()
            else:
                corner = pb + right * o + right2 * o2
            verts.append(corner)
            offs.append(0.5 * (o + o2))
            widths.append(w)
            pending.append(("node", len(verts) - 1, 0.0, None))
        else:
            verts.append(pb + right * o)
            offs.append(o)
            widths.append(w)
    v = np.asarray(verts)
    s_v = np.concatenate([[0.0], np.cumsum(np.hypot(*np.diff(v, axis=0).T))])
    raw = resample_polyline(v, LANE_STEP_M)
    smooth = moving_average(raw, int(1.5 / LANE_STEP_M))
    xy = resample_polyline(smooth, LANE_STEP_M)
    s = np.arange(len(xy)) * LANE_STEP_M
    s_raw = np.linspace(0.0, s_v[-1], len(raw))
    # Map raw-vertex arc length onto the smoothed lane's arc length (they differ at corners).
    s_scale = s[-1] / max(s_raw[-1], 1e-9)
    offset = moving_average(np.interp(s / s_scale, s_v, np.asarray(offs)), 15)
    width = np.interp(s / s_scale, s_v, np.asarray(widths))
    tangent = np.gradient(xy, axis=0)
    tangent /= np.linalg.norm(tangent, axis=1, keepdims=True)
    left = np.stack([-tangent[:, 1], tangent[:, 0]], axis=1)
    bound_l, bound_r = _free_room(scene, xy, left, offset, width)
    lane = Lane(xy, s, tangent, left, offset, width, bound_l, bound_r)
    features = _features(scene, nodes, lane, pending, s_v, s_scale)
    return Route(tuple(nodes), lane, features)


def _free_room(scene, xy, left, offset, width) -> tuple[np.ndarray, np.ndarray]:
    """Lateral room from the lane to obstacles, capped at the walkway edge plus a little lawn."""
    step = 5
    idx = np.arange(0, len(xy), step)
    out = []
    for sign in (1.0, -1.0):
        dirs = left[idx] * sign
        r = cast_rays_segments_multi(xy[idx], dirs, scene.segs)
        rc = cast_rays_circles_multi(xy[idx], dirs, scene.circles)
        d = np.minimum(r.min(axis=1, initial=np.inf), rc.min(axis=1, initial=np.inf))
        out.append(np.interp(np.arange(len(xy)), idx, np.minimum(d, 30.0)))
    grass = 0.8 if scene.family == "campus" else 0.0
    cap_left = offset + width / 2 + grass
    cap_right = width / 2 - offset + grass
    return np.minimum(out[0], cap_left), np.minimum(out[1], cap_right)


def _features(scene, nodes, lane: Lane, pending, s_v, s_scale) -> tuple[RouteFeature, ...]:
    feats = []
    node_k = 0
    for kind, vi, _, gate in pending:
        s_feat = float(s_v[vi] * s_scale)
        if kind == "gate":
            centre = np.asarray(gate.centre_xy)
            s_arr, _ = lane.project(centre[None], s_feat, 8.0, 8.0)
            k = int(lane.index(s_arr[0]))
            t = (float(lane.tangent[k][0]), float(lane.tangent[k][1]))
            feats.append(
                RouteFeature(
                    "gate", float(s_arr[0]), None, 0, False, t, t, tuple(gate.centre_xy), gate
                )
            )
            continue
        node_k += 1
        prev, node, nxt = nodes[node_k - 1], nodes[node_k], nodes[node_k + 1]
        d_in = np.subtract(node, prev)
        d_out = np.subtract(nxt, node)
        cross = int(d_in[0] * d_out[1] - d_in[1] * d_out[0])
        blind = False
        if cross != 0:
            quad = (int(np.sign(d_out[0] - d_in[0])), int(np.sign(d_out[1] - d_in[1])))
            blind = scene.corner_is_blind(node, quad)
        centre = scene.node_xy(node)
        s_arr, _ = lane.project(centre[None], s_feat, 8.0, 8.0)
        feats.append(
            RouteFeature(
                "node",
                float(s_arr[0]),
                node,
                cross,
                blind,
                (float(d_in[0]), float(d_in[1])),
                (float(d_out[0]), float(d_out[1])),
                (float(centre[0]), float(centre[1])),
            )
        )
    return tuple(sorted(feats, key=lambda f: f.s_m))
