"""Draw one scenario into a viser scene (viser 1.1.1): pure functions over a ``SceneApi``.

The scene is the robot frame at t (REP 103, z up, which is viser's ``+z`` default): the robot
is at the origin, so the scene is already re-centred on its pose. That matters because viser
sends point clouds as float16 by default, whose spacing grows with magnitude: within 16 m of
the origin (the demonstration, the plans, the goal, nearby people) a coordinate is off by at
most 4 mm, 8 mm out to 32 m and 3 cm at 100 m (a VLP-16's far returns). Odometry or UTM
coordinates hundreds of metres from their origin would be off by decimetres (viser#427).

Node names (stable; tests and the live viewer's controls rely on them)::

    /grid                          ground grid over the scene's extent
    /lidar/scan_00 ... scan_NN     one cloud per scan of the window, oldest first, by height
    /demo                          the human demonstration (green)
    /plans/<label>                 each planner's stored path (label: "move_base", "x#12")
    /plans/<label>/hausdorff       the segment realising its Hausdorff distance
    /people/detected/p<i>          detected people as cylinders; .../velocity arrows
    /people/truth/<name>           simulator ground truth (synthetic bags); .../velocity
    /robot, /robot/body, /robot/heading, /robot/trail   footprint box, heading, 2 s odometry
    /goal, /goal/label             the goal 10 m ahead on the demonstration
"""

from __future__ import annotations

import re
from dataclasses import dataclass, field
from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import NDArray

from server.viz.scene_payload import PeopleLayer, SceneData

if TYPE_CHECKING:
    from viser import SceneApi

# Okabe-Ito (colour-blind safe); green is kept for the demonstration.
DEMO_RGB = (0, 158, 115)
PLAN_RGB = (
    (213, 94, 0),
    (0, 114, 178),
    (204, 121, 167),
    (230, 159, 0),
    (86, 180, 233),
    (120, 120, 120),
)
PERSON_HEIGHT_M = 1.7  # cylinders for people: a standing adult
PERSON_RADIUS_M = 0.25  # where the source gives no size (ground truth)
ROBOT_HEIGHT_M = {"jackal": 0.25, "spot": 0.6}  # m, for the footprint box
PATH_Z_M = 0.03  # paths float just above the grid so they are not z-fighting with it
# Height colour ramp (viridis stops) over this z range, metres above base_link.
Z_RANGE_M = (-0.5, 2.5)
_VIRIDIS = np.array(
    [[68, 1, 84], [59, 82, 139], [33, 145, 140], [94, 201, 98], [253, 231, 37]], dtype=np.float64
)


@dataclass
class SceneNodes:
    """Names of what :func:`draw_scenario` added, grouped for the live viewer's controls."""

    scans: list[str] = field(default_factory=list)  # oldest first, aligned with scan_dt_s
    scan_dt_s: list[float] = field(default_factory=list)
    plans: dict[str, str] = field(default_factory=dict)  # plan label -> node name
    all: list[str] = field(default_factory=list)


def node_label(label: str) -> str:
    """A plan label as a scene-tree name part ('/' would nest, odd characters are dropped)."""
    return re.sub(r"[^A-Za-z0-9_.#-]", "_", label)


def height_colours(z_m: NDArray[np.floating]) -> NDArray[np.uint8]:
    """(N,) heights -> (N, 3) uint8 RGB along the viridis ramp over :data:`Z_RANGE_M`."""
    lo, hi = Z_RANGE_M
    f = np.clip((np.asarray(z_m, dtype=np.float64) - lo) / (hi - lo), 0.0, 1.0)
    stops = np.linspace(0.0, 1.0, _VIRIDIS.shape[0])
    rgb = np.column_stack([np.interp(f, stops, _VIRIDIS[:, c]) for c in range(3)])
    return rgb.astype(np.uint8)


def _segments(xy: NDArray[np.float64], z: float) -> NDArray[np.float32]:
    """(N, 2) polyline -> (N - 1, 2, 3) segments at height ``z``."""
    p = np.column_stack([xy, np.full(xy.shape[0], z)]).astype(np.float32)
    return np.stack([p[:-1], p[1:]], axis=1)


def scene_extent(data: SceneData, margin_m: float = 3.0) -> tuple[float, float, float, float]:
    """(x_min, x_max, y_min, y_max) around robot, demonstration, goal and plans."""
    parts = [np.zeros((1, 2)), data.demo_xy_m, data.goal_xy_m[None, :]]
    parts += [p.path_xy_m for p in data.plans if p.path_xy_m is not None and p.path_xy_m.size]
    xy = np.vstack(parts)
    lo, hi = xy.min(axis=0) - margin_m, xy.max(axis=0) + margin_m
    return float(lo[0]), float(hi[0]), float(lo[1]), float(hi[1])


def _draw_people(
    scene: SceneApi, root: str, layer: PeopleLayer, rgb: tuple[int, int, int], *, wireframe: bool
) -> list[str]:
    names = []
    n = layer.xy_m.shape[0]
    for i in range(n):
        part = node_label(layer.names[i]) if layer.names else f"p{i}"
        name = f"{root}/{part}"
        radius = PERSON_RADIUS_M if layer.radius_m is None else max(float(layer.radius_m[i]), 0.15)
        scene.add_cylinder(
            name,
            radius=radius,
            height=PERSON_HEIGHT_M,
            color=rgb,
            wireframe=wireframe,
            opacity=None if wireframe else 0.7,
            position=(float(layer.xy_m[i, 0]), float(layer.xy_m[i, 1]), PERSON_HEIGHT_M / 2),
        )
        names.append(name)
    if n:
        # Heading arrows: one second of the velocity, at hip height.
        start = np.column_stack([layer.xy_m, np.full(n, 1.0)])
        end = start + np.column_stack([layer.v_mps, np.zeros(n)])
        scene.add_arrows(
            f"{root}/velocity",
            np.stack([start, end], axis=1).astype(np.float32),
            rgb,
            shaft_radius=0.03,
            head_radius=0.08,
            head_length=0.15,
        )
        names.append(f"{root}/velocity")
    return names


def draw_scenario(scene: SceneApi, data: SceneData) -> SceneNodes:
    """Add every layer of ``data`` to ``scene`` (which should be empty: call ``reset`` first)."""
    nodes = SceneNodes()
    x0, x1, y0, y1 = scene_extent(data)
    scene.add_grid(
        "/grid",
        width=x1 - x0,
        height=y1 - y0,
        cell_size=0.5,
        section_size=1.0,
        position=((x0 + x1) / 2, (y0 + y1) / 2, 0.0),
    )
    nodes.all.append("/grid")
    pts = data.points_xyz_m
    for s in range(data.scan_offsets.shape[0] - 1):
        chunk = pts[data.scan_offsets[s] : data.scan_offsets[s + 1]]
        name = f"/lidar/scan_{s:02d}"
        scene.add_point_cloud(
            name, chunk, height_colours(chunk[:, 2]), point_size=0.04, point_shape="circle"
        )
        nodes.scans.append(name)
        nodes.scan_dt_s.append(float(data.scan_dt_s[s]))
    nodes.all += nodes.scans
    if data.demo_xy_m.shape[0] > 1:
        scene.add_line_segments(
            "/demo", _segments(data.demo_xy_m, PATH_Z_M), DEMO_RGB, thickness=0.06
        )
        nodes.all.append("/demo")
    for k, plan in enumerate(data.plans):
        if plan.path_xy_m is None or plan.path_xy_m.shape[0] < 2:
            continue
        rgb = PLAN_RGB[k % len(PLAN_RGB)]
        name = f"/plans/{node_label(plan.label)}"
        scene.add_line_segments(name, _segments(plan.path_xy_m, PATH_Z_M), rgb, thickness=0.04)
        nodes.plans[plan.label] = name
        nodes.all.append(name)
        if plan.pair is not None:
            seg = np.array([[[*plan.pair.xy_a, 0.1], [*plan.pair.xy_b, 0.1]]], dtype=np.float32)
            scene.add_line_segments(f"{name}/hausdorff", seg, rgb, thickness=0.02)
            nodes.all.append(f"{name}/hausdorff")
    if data.people_detected is not None:
        nodes.all += _draw_people(
            scene, "/people/detected", data.people_detected, (230, 159, 0), wireframe=False
        )
    if data.people_truth is not None:
        nodes.all += _draw_people(
            scene, "/people/truth", data.people_truth, (90, 90, 90), wireframe=True
        )
    poly = data.footprint_xy_m
    size = poly.max(axis=0) - poly.min(axis=0)
    centre = (poly.max(axis=0) + poly.min(axis=0)) / 2
    h = ROBOT_HEIGHT_M.get(data.robot, 0.3)
    scene.add_frame("/robot", show_axes=False)  # at the origin: children are relative to it
    scene.add_box(
        "/robot/body",
        color=(40, 40, 40),
        dimensions=(float(size[0]), float(size[1]), h),
        position=(float(centre[0]), float(centre[1]), h / 2),
    )
    scene.add_arrows(
        "/robot/heading",
        np.array([[[0.0, 0.0, h / 2 + 0.05], [1.0, 0.0, h / 2 + 0.05]]], dtype=np.float32),
        (40, 40, 40),
        shaft_radius=0.03,
        head_radius=0.08,
        head_length=0.2,
    )
    nodes.all += ["/robot", "/robot/body", "/robot/heading"]
    trail = data.odom_history[:, 1:3]
    if trail.shape[0] > 1:
        scene.add_line_segments(
            "/robot/trail", _segments(trail, PATH_Z_M), (40, 40, 40), thickness=0.03
        )
        nodes.all.append("/robot/trail")
    gx, gy = float(data.goal_xy_m[0]), float(data.goal_xy_m[1])
    scene.add_icosphere("/goal", radius=0.25, color=(240, 228, 66), position=(gx, gy, 0.25))
    scene.add_label("/goal/label", "goal", position=(0.0, 0.0, 0.4))
    nodes.all += ["/goal", "/goal/label"]
    return nodes


def show_until(scene: SceneApi, nodes: SceneNodes, dt_s: float) -> None:
    """Show the scans taken up to ``dt_s`` (s relative to t, <= 0), hide the later ones."""
    for name, dt in zip(nodes.scans, nodes.scan_dt_s, strict=True):
        handle = scene.get_handle_by_name(name)
        if handle is not None:
            handle.visible = dt <= dt_s + 1e-9


def show_plans(scene: SceneApi, nodes: SceneNodes, visible: set[str]) -> None:
    """Show the plans whose labels are in ``visible`` (their Hausdorff segments follow)."""
    for label, name in nodes.plans.items():
        handle = scene.get_handle_by_name(name)
        if handle is not None:
            handle.visible = label in visible
