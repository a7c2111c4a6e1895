"""HATEB elastic bands: safety around an oncoming person, limits, obstacles, determinism."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest

from server.planners.costmap import Costmap
from server.planners.hateb import (
    HatebConfig,
    auto_resize,
    human_robot_clearance_m,
    init_robot_band,
    optimise_bands,
)

STRAIGHT = np.column_stack([np.linspace(0.0, 10.0, 201), np.zeros(201)])
EMPTY = Costmap(np.zeros((200, 300), dtype=np.uint8), 0.05, (-2.0, -5.0))
ONCOMING = np.array([[1.8, 0.1, -0.8, 0.0]])  # 1.8 m ahead, walking at the robot
SAFE = HatebConfig(use_human_robot_safety_c=True)


def _speeds(band: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    dt = band[:-1, 3]
    v = np.linalg.norm(np.diff(band[:, :2], axis=0), axis=1) / dt
    dth = (np.diff(band[:, 2]) + np.pi) % (2 * np.pi) - np.pi
    return v, dth / dt


@pytest.fixture(scope="module")
def oncoming() -> tuple:
    straight = optimise_bands(STRAIGHT, ONCOMING, EMPTY, replace(SAFE, no_outer_iterations=0))
    optimised = optimise_bands(STRAIGHT, ONCOMING, EMPTY, SAFE, robot_vel=(0.3, 0.0))
    return straight, optimised


def test_band_keeps_the_safety_distance_from_an_oncoming_person(oncoming) -> None:
    straight, optimised = oncoming
    a = SAFE.min_human_robot_dist_m
    assert human_robot_clearance_m(straight, SAFE.human_radius_m)[0] < a  # straight violates
    assert human_robot_clearance_m(optimised, SAFE.human_radius_m)[0] >= a
    assert np.abs(optimised.robot[:, 1]).max() > 0.2  # by swerving, not only by waiting
    assert np.allclose(optimised.robot[[0, -1], :2], [[0.0, 0.0], [3.0, 0.0]])  # ends fixed


def test_band_respects_velocity_limits(oncoming) -> None:
    cfg = HatebConfig()
    free = optimise_bands(STRAIGHT, np.zeros((0, 4)), EMPTY, cfg, robot_vel=(0.0, 0.0)).robot
    turn = np.column_stack([np.linspace(0.0, 3.0, 61), np.linspace(0.0, 3.0, 61) ** 2 / 6])
    curved = optimise_bands(turn, np.zeros((0, 4)), EMPTY, cfg).robot
    for band in (free, curved):
        v, w = _speeds(band)
        # Soft TEB bounds (penalty from limit - epsilon, weight 2 vs time-optimal 1): 10 % slack.
        assert v.max() <= cfg.max_vel_x_mps * 1.1
        assert np.abs(w).max() <= cfg.max_vel_theta_radps * 1.1
        assert (band[:-1, 3] > 0).all()
    # Starting at rest, acceleration is bounded: the first step is slow.
    assert _speeds(free)[0][0] < 0.25
    # Against the safety edge (weight 20) the weight-2 velocity bound may give way on a step or
    # two, as in TEB; the band as a whole keeps to it.
    v, _ = _speeds(oncoming[1].robot)
    assert np.mean(v <= SAFE.max_vel_x_mps * 1.1) >= 0.9


def test_empty_map_band_is_straight_and_deterministic() -> None:
    a = optimise_bands(STRAIGHT, np.zeros((0, 4)), EMPTY)
    b = optimise_bands(STRAIGHT, np.zeros((0, 4)), None)
    assert a.humans == ()
    assert np.abs(a.robot[:, 1]).max() < 1e-3 and np.abs(a.robot[:, 2]).max() < 1e-2
    assert np.allclose(a.robot, b.robot, atol=1e-9)  # no lethal cell == no costmap
    # Time-optimal against the velocity bound: dt near 0.1 m / 0.4 m/s per 0.1 m step.
    assert np.median(_speeds(a.robot)[0]) == pytest.approx(0.4, abs=0.05)


def test_optimisation_is_deterministic(oncoming) -> None:
    a = oncoming[1]
    b = optimise_bands(STRAIGHT, ONCOMING, EMPTY, SAFE, robot_vel=(0.3, 0.0))
    assert np.array_equal(a.robot, b.robot)
    assert all(np.array_equal(x, y) for x, y in zip(a.humans, b.humans, strict=True))
    assert a.cost == b.cost and a.nfev == b.nfev


def test_band_keeps_clear_of_an_obstacle() -> None:
    cost = EMPTY.cost.copy()
    cost[100 - 7 : 100 - 3, 70:80] = 254  # a 0.5 m block 0.15-0.35 m right of the path
    cm = Costmap(cost, 0.05, (-2.0, -5.0))
    band = optimise_bands(STRAIGHT, np.zeros((0, 4)), cm).robot
    ys, xs = np.nonzero(cost == 254)
    cells = np.column_stack([-2.0 + (xs + 0.5) * 0.05, -5.0 + (ys + 0.5) * 0.05])
    d = np.linalg.norm(band[:, None, :2] - cells[None], axis=2).min()
    assert d >= HatebConfig().min_obstacle_dist_m - 0.05
    assert band[:, 1].max() > 0.2  # moved left, away from the block


def test_auto_resize_brings_dt_to_the_reference() -> None:
    cfg = HatebConfig()
    poses, dt = init_robot_band(STRAIGHT, cfg)
    assert dt.min() > cfg.dt_ref_s + cfg.dt_hysteresis_s  # 0.4 m at 0.4 m/s: 1 s
    poses, dt = auto_resize(poses, dt, cfg)
    assert (dt >= cfg.dt_ref_s - cfg.dt_hysteresis_s).all()
    assert (dt <= cfg.dt_ref_s + cfg.dt_hysteresis_s).all()
    assert poses.shape[0] == dt.shape[0] + 1
    assert np.allclose(poses[-1, :2], [3.0, 0.0])  # max_global_plan_lookahead_dist
