"""Static 2D scenes with heights: a campus of sidewalks and buildings, or an indoor lab.

Both families are a street grid: node (i, j) sits at ``(grid_x_m[i], grid_y_m[j])``; the
"vertical" walkway i runs along x = grid_x_m[i] with width ``width_x_m[i]`` and the
"horizontal" walkway j along y = grid_y_m[j] with width ``width_y_m[j]``. Blocks between
walkways hold buildings or plazas (campus) or rooms (lab). Everything is expressed in the
world frame, which is also the odom frame of every bag (odometry starts wherever the route
starts, so poses are not near the origin).

Obstacles are wall segments and circles (trees), each with a height and a material, so the
LiDAR can decide whether an elevated beam hits them.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from server.sim.geometry import rect_segments, wall_with_gaps

# Materials (index into lidar.INTENSITY_BY_MATERIAL and camera colours).
MAT_GROUND = 0
MAT_CONCRETE = 1
MAT_DRYWALL = 2
MAT_BENCH = 3
MAT_TREE = 4
MAT_PERSON = 5
MAT_TABLE = 6
MAT_GATE = 7

PERSON_HEIGHT_M = 1.7
GATE_WALL_HEIGHT_M = 3.0
BENCH_HEIGHT_M = 0.5
HEDGE_HEIGHT_M = 0.6

Node = tuple[int, int]


@dataclass(frozen=True)
class Block:
    """The area between four walkways; ``rect`` is the building/room footprint if any."""

    kind: str  # "building" | "plaza" | "room"
    rect: tuple[float, float, float, float] | None  # x0 y0 x1 y1 (m), world frame
    interior: tuple[float, float, float, float]  # the whole block between walkway edges


@dataclass(frozen=True)
class Gate:
    """A wall across a walkway with one opening (a doorway the route must pass through)."""

    edge: tuple[Node, Node]  # sorted node pair of the walkway it blocks
    centre_xy: tuple[float, float]  # middle of the opening, on the walkway centreline
    gap_m: float


@dataclass(frozen=True)
class Scene:
    """Static geometry of one family/seed."""

    family: str
    grid_x_m: np.ndarray
    grid_y_m: np.ndarray
    width_x_m: np.ndarray  # width of walkway i (along x = grid_x_m[i])
    width_y_m: np.ndarray
    segs: np.ndarray  # (M, 4) walls x0 y0 x1 y1
    seg_height_m: np.ndarray  # (M,)
    seg_material: np.ndarray  # (M,) int
    circles: np.ndarray  # (K, 3) x y r of static round obstacles
    circle_height_m: np.ndarray
    circle_material: np.ndarray
    blocks: dict[Node, Block] = field(default_factory=dict)  # keyed by lower-left node
    gates: tuple[Gate, ...] = ()

    @property
    def nx(self) -> int:
        return len(self.grid_x_m)

    @property
    def ny(self) -> int:
        return len(self.grid_y_m)

    def node_xy(self, node: Node) -> np.ndarray:
        return np.array([self.grid_x_m[node[0]], self.grid_y_m[node[1]]])

    def walkway_width_m(self, a: Node, b: Node) -> float:
        """Width of the walkway on edge a–b (edges are axis aligned)."""
        if a[0] == b[0]:
            return float(self.width_x_m[a[0]])
        return float(self.width_y_m[a[1]])

    def corner_is_blind(self, node: Node, quadrant: tuple[int, int]) -> bool:
        """True where a building/room fills the corner of ``node`` in ``quadrant`` (±1, ±1)."""
        bi = node[0] if quadrant[0] > 0 else node[0] - 1
        bj = node[1] if quadrant[1] > 0 else node[1] - 1
        block = self.blocks.get((bi, bj))
        if block is None or block.rect is None:
            return False
        if self.family == "lab":
            return True
        x0, y0, x1, y1 = block.rect
        ix0, iy0, ix1, iy1 = block.interior
        mx = (x0 - ix0) if quadrant[0] > 0 else (ix1 - x1)
        my = (y0 - iy0) if quadrant[1] > 0 else (iy1 - y1)
        return mx <= 1.0 and my <= 1.0


class _Builder:
    """Collects obstacles while a scene is being laid out."""

    def __init__(self) -> None:
        self.segs: list[tuple[float, ...]] = []
        self.seg_h: list[float] = []
        self.seg_m: list[int] = []
        self.circles: list[tuple[float, float, float]] = []
        self.circle_h: list[float] = []
        self.circle_m: list[int] = []

    def walls(self, segs: list[tuple[float, ...]], height_m: float, material: int) -> None:
        self.segs += segs
        self.seg_h += [height_m] * len(segs)
        self.seg_m += [material] * len(segs)

    def circle(self, x: float, y: float, r: float, height_m: float, material: int) -> None:
        self.circles.append((x, y, r))
        self.circle_h.append(height_m)
        self.circle_m.append(material)

    def arrays(self) -> dict[str, np.ndarray]:
        return {
            "segs": np.asarray(self.segs, dtype=float).reshape(-1, 4),
            "seg_height_m": np.asarray(self.seg_h, dtype=float),
            "seg_material": np.asarray(self.seg_m, dtype=np.int64),
            "circles": np.asarray(self.circles, dtype=float).reshape(-1, 3),
            "circle_height_m": np.asarray(self.circle_h, dtype=float),
            "circle_material": np.asarray(self.circle_m, dtype=np.int64),
        }


def _grid(rng: np.random.Generator, n: int, gap_lo: float, gap_hi: float) -> np.ndarray:
    return np.concatenate([[0.0], np.cumsum(rng.uniform(gap_lo, gap_hi, n - 1))])


def _interior(gx, gy, wx, wy, i: int, j: int) -> tuple[float, float, float, float]:
    return (
        float(gx[i] + wx[i] / 2),
        float(gy[j] + wy[j] / 2),
        float(gx[i + 1] - wx[i + 1] / 2),
        float(gy[j + 1] - wy[j + 1] / 2),
    )


def _edges(nx: int, ny: int) -> list[tuple[Node, Node]]:
    out = [((i, j), (i + 1, j)) for i in range(nx - 1) for j in range(ny)]
    out += [((i, j), (i, j + 1)) for i in range(nx) for j in range(ny - 1)]
    return out


def _flanking_blocks(edge: tuple[Node, Node]) -> tuple[Node, Node]:
    (i, j), (i2, j2) = edge
    if j == j2:  # horizontal walkway: blocks south and north of it
        return (i, j - 1), (i, j)
    return (i - 1, j), (i, j)  # vertical walkway: blocks west and east


def build_scene(family: str, seed: int) -> Scene:
    """Lay out the scene for ``family`` from ``seed`` (same inputs → same scene)."""
    rng = np.random.default_rng([seed, 0 if family == "campus" else 1, 7])
    if family == "campus":
        return _build_campus(rng)
    if family == "lab":
        return _build_lab(rng)
    raise ValueError(f"unknown scene family {family!r}; expected 'campus' or 'lab'")


def _build_campus(rng: np.random.Generator) -> Scene:
    nx = ny = 6
    gx, gy = _grid(rng, nx, 38.0, 52.0), _grid(rng, ny, 38.0, 52.0)
    wx, wy = rng.uniform(2.5, 4.0, nx), rng.uniform(2.5, 4.0, ny)
    b = _Builder()
    blocks: dict[Node, Block] = {}
    for i in range(nx - 1):
        for j in range(ny - 1):
            interior = _interior(gx, gy, wx, wy, i, j)
            ix0, iy0, ix1, iy1 = interior
            if rng.random() < 0.72:
                # Small set-backs make blind corners; large ones leave lawns beside sidewalks.
                small = rng.random(4) < 0.45
                m = np.where(small, rng.uniform(0.3, 0.8, 4), rng.uniform(1.5, 4.0, 4))
                rect = (ix0 + m[0], iy0 + m[1], ix1 - m[2], iy1 - m[3])
                b.walls(rect_segments(*rect), float(rng.uniform(6.0, 12.0)), MAT_CONCRETE)
                blocks[(i, j)] = Block("building", rect, interior)
            else:
                blocks[(i, j)] = Block("plaza", None, interior)
                for _ in range(int(rng.integers(3, 7))):
                    cx = rng.uniform(ix0 + 3.0, ix1 - 3.0)
                    cy = rng.uniform(iy0 + 3.0, iy1 - 3.0)
                    if rng.random() < 0.5:
                        bench = (cx - 0.8, cy - 0.25, cx + 0.8, cy + 0.25)
                    else:
                        bench = (cx - 0.25, cy - 0.8, cx + 0.25, cy + 0.8)
                    b.walls(rect_segments(*bench), BENCH_HEIGHT_M, MAT_BENCH)
    _campus_hedges(blocks, b)
    gates = _campus_gates(rng, gx, gy, blocks, b)
    _campus_trees(rng, gx, gy, wx, wy, blocks, gates, b)
    return Scene("campus", gx, gy, wx, wy, blocks=blocks, gates=tuple(gates), **b.arrays())


def _campus_hedges(blocks: dict[Node, Block], b: _Builder) -> None:
    """Low L-shaped hedges at lawn corners: people keep to the paths round a crossing."""
    for block in blocks.values():
        ix0, iy0, ix1, iy1 = block.interior
        for cx, cy, sx, sy in (
            (ix0, iy0, 1, 1),
            (ix1, iy0, -1, 1),
            (ix1, iy1, -1, -1),
            (ix0, iy1, 1, -1),
        ):
            if block.rect is not None:
                x0, y0, x1, y1 = block.rect
                mx = (x0 - ix0) if sx > 0 else (ix1 - x1)
                my = (y0 - iy0) if sy > 0 else (iy1 - y1)
                if min(mx, my) < 0.9:
                    continue
                arm_x, arm_y = min(6.0, mx + 0.5 * (x1 - x0)), min(6.0, my + 0.5 * (y1 - y0))
            else:
                arm_x = arm_y = 6.0
            px, py = cx + sx * 0.3, cy + sy * 0.3
            b.walls(
                [(px, py, px + sx * arm_x, py), (px, py, px, py + sy * arm_y)],
                HEDGE_HEIGHT_M,
                MAT_TREE,
            )


def _campus_gates(rng, gx, gy, blocks, b: _Builder) -> list[Gate]:
    gates = []
    for edge in _edges(len(gx), len(gy)):
        lo, hi = _flanking_blocks(edge)
        blo, bhi = blocks.get(lo), blocks.get(hi)
        if blo is None or bhi is None or blo.rect is None or bhi.rect is None:
            continue
        if rng.random() > 0.2:
            continue
        (i, j), (i2, j2) = edge
        gap = float(rng.uniform(1.2, 1.6))
        if j == j2:  # wall runs along y across a horizontal walkway
            x = 0.5 * (gx[i] + gx[i2])
            a, c = np.array([x, blo.rect[3]]), np.array([x, bhi.rect[1]])
            centre = (float(x), float(gy[j]))
            mid = gy[j] - blo.rect[3]
        else:
            y = 0.5 * (gy[j] + gy[j2])
            a, c = np.array([blo.rect[2], y]), np.array([bhi.rect[0], y])
            centre = (float(gx[i]), float(y))
            mid = gx[i] - blo.rect[2]
        b.walls(
            wall_with_gaps(a, c, [(mid - gap / 2, mid + gap / 2)]), GATE_WALL_HEIGHT_M, MAT_GATE
        )
        gates.append(Gate(edge, centre, gap))
    return gates


def _campus_trees(rng, gx, gy, wx, wy, blocks, gates, b: _Builder) -> None:
    """Trees on lawns beside sidewalks, kept off corners and doorways."""
    gate_xy = np.array([g.centre_xy for g in gates]).reshape(-1, 2)
    for edge in _edges(len(gx), len(gy)):
        (i, j), (i2, j2) = edge
        horizontal = j == j2
        for side, blk in zip((-1, 1), _flanking_blocks(edge), strict=True):
            block = blocks.get(blk)
            if block is None:
                continue
            w = wy[j] if horizontal else wx[i]
            if block.rect is not None:
                r = block.rect
                if horizontal:
                    lawn = r[1] - (gy[j] + w / 2) if side > 0 else (gy[j] - w / 2) - r[3]
                else:
                    lawn = r[0] - (gx[i] + w / 2) if side > 0 else (gx[i] - w / 2) - r[2]
                if lawn < 1.8:
                    continue
            off = w / 2 + 0.9
            if horizontal:
                a, c = gx[i] + wx[i] / 2 + 3.0, gx[i2] - wx[i2] / 2 - 3.0
            else:
                a, c = gy[j] + wy[j] / 2 + 3.0, gy[j2] - wy[j2] / 2 - 3.0
            t = a + rng.uniform(2.0, 6.0)
            while t < c:
                xy = (t, gy[j] + side * off) if horizontal else (gx[i] + side * off, t)
                if len(gate_xy) == 0 or np.min(np.hypot(*(gate_xy - xy).T)) > 4.0:
                    b.circle(
                        float(xy[0]),
                        float(xy[1]),
                        float(rng.uniform(0.15, 0.3)),
                        float(rng.uniform(4.0, 8.0)),
                        MAT_TREE,
                    )
                t += rng.uniform(7.0, 13.0)


def _build_lab(rng: np.random.Generator) -> Scene:
    nx = ny = 5
    gx, gy = _grid(rng, nx, 10.0, 16.0), _grid(rng, ny, 10.0, 16.0)
    wx, wy = rng.uniform(1.8, 2.2, nx), rng.uniform(1.8, 2.2, ny)
    b = _Builder()
    blocks: dict[Node, Block] = {}
    for i in range(nx - 1):
        for j in range(ny - 1):
            interior = _interior(gx, gy, wx, wy, i, j)
            x0, y0, x1, y1 = interior
            corners = [np.array(p) for p in ((x0, y0), (x1, y0), (x1, y1), (x0, y1))]
            for k in range(4):
                a, c = corners[k], corners[(k + 1) % 4]
                length = float(np.hypot(*(c - a)))
                gaps = []
                if rng.random() < 0.5 and length > 4.0:
                    d0 = rng.uniform(1.5, length - 2.6)
                    gaps.append((d0, d0 + rng.uniform(0.9, 1.1)))
                b.walls(wall_with_gaps(a, c, gaps), GATE_WALL_HEIGHT_M, MAT_DRYWALL)
            for _ in range(int(rng.integers(1, 3))):
                cx, cy = rng.uniform(x0 + 2.0, x1 - 2.0), rng.uniform(y0 + 2.0, y1 - 2.0)
                b.walls(rect_segments(cx - 0.75, cy - 0.4, cx + 0.75, cy + 0.4), 0.75, MAT_TABLE)
            blocks[(i, j)] = Block("room", interior, interior)
    # Outer walls close the perimeter corridors.
    ox0, ox1 = gx[0] - wx[0] / 2, gx[-1] + wx[-1] / 2
    oy0, oy1 = gy[0] - wy[0] / 2, gy[-1] + wy[-1] / 2
    b.walls(rect_segments(ox0, oy0, ox1, oy1), GATE_WALL_HEIGHT_M, MAT_DRYWALL)
    gates = []
    for edge in _edges(nx, ny):
        if rng.random() > 0.18:
            continue
        (i, j), (i2, j2) = edge
        gap = float(rng.uniform(1.2, 1.4))
        if j == j2:
            x = 0.5 * (gx[i] + gx[i2])
            a, c = np.array([x, gy[j] - wy[j] / 2]), np.array([x, gy[j] + wy[j] / 2])
            centre = (float(x), float(gy[j]))
        else:
            y = 0.5 * (gy[j] + gy[j2])
            a, c = np.array([gx[i] - wx[i] / 2, y]), np.array([gx[i] + wx[i] / 2, y])
            centre = (float(gx[i]), float(y))
        half = float(np.hypot(*(c - a))) / 2
        b.walls(
            wall_with_gaps(a, c, [(half - gap / 2, half + gap / 2)]), GATE_WALL_HEIGHT_M, MAT_GATE
        )
        gates.append(Gate(edge, centre, gap))
    return Scene("lab", gx, gy, wx, wy, blocks=blocks, gates=tuple(gates), **b.arrays())
