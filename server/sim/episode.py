"""One bag's simulation: route, situations, pedestrians, demonstrator, sensors → bag file.

Time runs in fixed steps of 1/50 s (the odometry rate). Per step the demonstrator sees the
current pedestrians and commands (v, vy, ω); odometry, /tf and the joystick are written with
that command; every 5th step a LiDAR revolution and the people ground truth, every 10th a
camera frame; then robot and pedestrians advance. Sim time 0 is the first odometry message.

Frames: the odom frame *is* the scene's world frame (odometry is drift-free here), base_link
sits on the ground plane under the robot, velodyne is fixed above base_link.
"""

from __future__ import annotations

import json
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from server.sim.bag_writer import SimBagWriter
from server.sim.camera import Camera
from server.sim.config import (
    EPOCH_BASE_S,
    CameraSpec,
    LidarSpec,
    RatesSpec,
    RobotSpec,
)
from server.sim.demonstrator import Demonstrator, DemonstratorParams, People, RobotState
from server.sim.geometry import Obstacles, point_segment_vectors
from server.sim.lidar import Vlp16, cull_obstacles
from server.sim.route import build_route
from server.sim.scene import MAT_PERSON, PERSON_HEIGHT_M, Scene
from server.sim.situations import OPEN, SCAND_TAGS, TAG_ORDER, SituationPlan, plan_situations
from server.sim.social_force import Crowd, SocialForceParams
from server.sim.teleop import encode

FAMILY_CODE = {"campus": 0, "lab": 1}
ROBOT_CODE = {"jackal": 0, "spot": 1}


@dataclass(frozen=True)
class EpisodeResult:
    situations: list[tuple[str, float, float]]  # (name, t_start_s, t_end_s), time order
    tags: list[str]
    duration_s: float


def simulate_bag(
    path: Path,
    scene: Scene,
    robot: RobotSpec,
    *,
    seed: int,
    bag_id: int,
    seconds: float,
    lidar_h_res_deg: float,
    camera: bool,
    marker: dict,
    progress: Callable[[float], None] | None = None,
) -> EpisodeResult:
    fam, rob = FAMILY_CODE[scene.family], ROBOT_CODE[robot.name]

    def rng(stream: int) -> np.random.Generator:
        return np.random.default_rng([seed, fam, rob, bag_id, stream])

    rates = RatesSpec()
    dt = 1.0 / rates.odom_hz
    n_steps = max(1, int(round(seconds * rates.odom_hz)))
    lidar_every = int(round(rates.odom_hz / LidarSpec().rate_hz))
    people_every = int(round(rates.odom_hz / rates.people_hz))
    cam_spec = CameraSpec()
    cam_every = int(round(rates.odom_hz / cam_spec.rate_hz))

    route = build_route(scene, rng(1), 1.3 * robot.v_cruise_mps * seconds + 60.0)
    plans, scripts = plan_situations(route, scene.family, rng(2), robot, scene)
    crowd = Crowd(scripts, SocialForceParams())
    v_cruise = robot.v_cruise_mps * float(rng(3).uniform(0.93, 1.07))
    demo = Demonstrator(route, robot, v_cruise, DemonstratorParams())
    lane = route.lane
    t0 = lane.tangent[0]
    st = RobotState(float(lane.xy[0, 0]), float(lane.xy[0, 1]), float(np.arctan2(t0[1], t0[0])))
    lidar = Vlp16(LidarSpec(h_res_deg=lidar_h_res_deg), robot.lidar_xyz_base_m[2], rng(4))
    cam = Camera(cam_spec) if camera else None
    noise = rng(5)
    sit_names = [p.name for p in plans]
    s_hist = np.zeros(n_steps)

    with SimBagWriter(path, robot, camera) as bag:
        t_base_ns = EPOCH_BASE_S * 1_000_000_000
        bag.write_tf_static(t_base_ns)
        bag.write_marker(t_base_ns, json.dumps(marker, sort_keys=True))
        walls_near = scene.segs
        for i in range(n_steps):
            t_s = i * dt
            t_ns = t_base_ns + int(round(t_s * 1e9))
            crowd.update_membership(st.s_m)
            act = np.flatnonzero(crowd.active)
            people = People(crowd.pos[act], crowd.vel[act], crowd.radius[act], crowd.standing[act])
            v, vy, w = demo.step(st, people, dt)
            s_hist[i] = st.s_m
            xy = np.array([st.x_m, st.y_m])
            v_rep = (
                v + noise.normal(0, 0.004),
                vy + noise.normal(0, 0.002) if robot.holonomic else 0.0,
            )
            w_rep = w + noise.normal(0, 0.003)
            bag.write_odom(t_ns, xy, st.yaw_rad, v_rep, w_rep)
            bag.write_tf(t_ns, xy, st.yaw_rad)
            axes, buttons = encode(robot.name, v, vy, w)
            bag.write_joy(t_ns, axes, buttons)
            if i % lidar_every == 0 or (cam is not None and i % cam_every == 0):
                circles = np.concatenate(
                    [scene.circles, np.column_stack([crowd.pos[act], crowd.radius[act]])]
                )
                c_h = np.concatenate([scene.circle_height_m, np.full(len(act), PERSON_HEIGHT_M)])
                c_m = np.concatenate([scene.circle_material, np.full(len(act), MAT_PERSON)])
                c, s_ = np.cos(st.yaw_rad), np.sin(st.yaw_rad)
                lx, ly, _ = robot.lidar_xyz_base_m
                sensor_xy = xy + np.array([c * lx - s_ * ly, s_ * lx + c * ly])
                obstacles = cull_obstacles(
                    sensor_xy,
                    Obstacles(
                        scene.segs, scene.seg_height_m, scene.seg_material, circles, c_h, c_m
                    ),
                )
                if i % lidar_every == 0:
                    bag.write_cloud(t_ns, lidar.scan(sensor_xy, st.yaw_rad, obstacles))
                if cam is not None and i % cam_every == 0:
                    bag.write_image(t_ns, cam.render_jpeg(sensor_xy, st.yaw_rad, obstacles))
            if i % people_every == 0:
                names = [f"p{pid}" for pid in crowd.pid[act]]
                tags = [
                    [
                        sit_names[crowd.scripts[k].situation],
                        "standing" if crowd.standing[k] else "walking",
                    ]
                    for k in act
                ]
                bag.write_people(t_ns, names, crowd.pos[act], crowd.vel[act], tags)
            # Advance robot (midpoint heading) and pedestrians.
            yaw_mid = st.yaw_rad + 0.5 * w * dt
            st.x_m += (v * np.cos(yaw_mid) - vy * np.sin(yaw_mid)) * dt
            st.y_m += (v * np.sin(yaw_mid) + vy * np.cos(yaw_mid)) * dt
            st.yaw_rad = float((st.yaw_rad + w * dt + np.pi) % (2 * np.pi) - np.pi)
            st.v_mps, st.vy_mps, st.w_radps = v, vy, w
            if i % 50 == 0:
                walls_near = _walls_near(scene, xy, 35.0)
            crowd.step(t_s, dt, walls_near, np.array([st.x_m, st.y_m]), robot.radius_m)
            if progress is not None and i % 50 == 0:
                progress(i / n_steps)
    duration = (n_steps - 1) * dt
    rows = situation_rows(plans, s_hist, dt, duration)
    tags = bag_tags(scene.family, [r[0] for r in rows])
    return EpisodeResult(rows, tags, duration)


def _walls_near(scene: Scene, xy: np.ndarray, radius_m: float) -> np.ndarray:
    if len(scene.segs) == 0:
        return scene.segs
    d, _ = point_segment_vectors(xy[None], scene.segs)
    return scene.segs[d[0] < radius_m]


def situation_rows(
    plans: list[SituationPlan], s_hist: np.ndarray, dt: float, duration_s: float
) -> list[tuple[str, float, float]]:
    """Time ranges (s since the first odometry) the robot spent in each lane stretch."""
    spans: list[tuple[str, float, float]] = []
    prev_end = 0.0
    for p in plans:
        if p.s_start_m - prev_end > 3.0:
            spans.append((OPEN, prev_end, p.s_start_m))
        spans.append((p.name, p.s_start_m, p.s_end_m))
        prev_end = p.s_end_m
    spans.append((OPEN, prev_end, np.inf))
    reach = np.maximum.accumulate(s_hist)  # progress never goes backwards for bookkeeping
    rows = []
    for name, s0, s1 in spans:
        i0 = int(np.searchsorted(reach, s0, side="left"))
        if i0 >= len(reach):
            break
        i1 = int(np.searchsorted(reach, s1, side="left"))
        t0, t1 = i0 * dt, min(i1 * dt, duration_s)
        if t1 - t0 >= 0.5:
            rows.append((name, round(t0, 2), round(t1, 2)))
    return rows


def bag_tags(family: str, situations: list[str]) -> list[str]:
    """SCAND-style labels for the situations present (indoors nothing is a "Sidewalk")."""
    tags = {SCAND_TAGS[s] for s in situations}
    if family == "lab":
        tags.discard("Sidewalk")
    return [t for t in TAG_ORDER if t in tags]
