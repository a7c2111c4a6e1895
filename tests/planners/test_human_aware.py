"""Kollmitz et al. human-aware lattice planner: social layers, timed A*, end to end."""

from __future__ import annotations

import dataclasses
from pathlib import Path

import numpy as np
import pytest

from server.planners.human_aware import (
    HumanAwareConfig,
    HumanAwarePlanner,
    plan_timed,
    predict_people,
    social_layers,
)
from server.planners.lattice import num_discrete_angles, num_velocity_levels

RES_M = 0.05
ORIGIN = (-2.5, -5.0)  # 15 x 10 m grid around start (0, 0) and goal (10, 0)
SHAPE = (200, 300)
GOAL = np.array([10.0, 0.0])
INSCRIBED_M = 0.265  # Jackal footprint with padding


def _hausdorff(a: np.ndarray, b: np.ndarray) -> float:
    d = np.hypot(*(a[:, None, :] - b[None, :, :]).transpose(2, 0, 1))
    return float(max(d.min(axis=1).max(), d.min(axis=0).max()))


def _person_distance(states: np.ndarray, people: np.ndarray, cfg: HumanAwareConfig) -> np.ndarray:
    """Distance of each lattice state to the person's predicted pose at that state's time."""
    pred = predict_people(people, cfg.prediction_time_resolution_s, cfg.num_predictions)
    k = np.minimum(np.round(states[:, 5] / cfg.time_resolution_s).astype(int), 19)
    return np.hypot(states[:, 0] - pred[k, 0, 0], states[:, 1] - pred[k, 0, 1])


def test_lattice_discretisation_matches_tbplanner() -> None:
    cfg = HumanAwareConfig()
    assert num_discrete_angles(cfg.acceleration_phi_radps2, cfg.time_resolution_s) == 17
    assert num_velocity_levels(0.0, 0.4, 0.4) == 2
    assert num_velocity_levels(-0.8, 0.8, 0.8) == 3


def test_constant_velocity_prediction() -> None:
    pred = predict_people(np.array([[1.0, 2.0, 0.4, -0.2]]), 0.5, 20)
    assert pred.shape == (20, 1, 4)
    np.testing.assert_allclose(pred[0, 0], [1.0, 2.0, 0.4, -0.2])
    np.testing.assert_allclose(pred[19, 0, :2], [1.0 + 19 * 0.5 * 0.4, 2.0 - 19 * 0.5 * 0.2])


def test_social_cost_matches_formula() -> None:
    cfg = HumanAwareConfig()
    # a person standing still at a cell corner, facing +x (atan2(0, 0) = 0)
    people = np.array([[0.0, 0.0, 0.0, 0.0]])
    pred = predict_people(people, 0.5, 20)
    origin = (-2.0, -2.0)
    layer = social_layers(pred, (80, 80), RES_M, origin, cfg)[0]
    rows, cols = np.mgrid[0:80, 0:80]
    pc = np.array([40, 40])  # the person's cell
    d_person = np.hypot(cols - pc[0], rows - pc[1]) * RES_M
    mx = (cols - pc[0]) * RES_M - cfg.offset_x_m
    my = (rows - pc[1]) * RES_M
    g = cfg.amplitude * np.exp(-(mx**2 / (2 * cfg.variance_x_m2) + my**2 / (2 * cfg.variance_y_m2)))
    expected = np.where(g < cfg.cutoff_amplitude, 0, np.minimum(g.astype(int), 254))
    expected = np.where(d_person < cfg.forbidden_radius_m, 254, expected)
    np.testing.assert_array_equal(layer, expected)
    # peak 0.2 m ahead (inside the lethal disk): 0.35 m ahead beats 0.35 m behind
    assert layer[40, 47] == int(225 * np.exp(-(0.15**2) / 0.5)) == 215
    assert layer[40, 33] == int(225 * np.exp(-(0.55**2) / 0.5)) == 122
    assert layer[40, 40 - 5] == 254 and layer[40, 40 - 6] < 254  # lethal strictly inside 0.3 m
    assert layer[40, 40 + 30] == 0  # 1.3 m ahead: beyond the 1.248 m cut-off radius
    # elongated along the heading: same distance ahead costs more than sideways
    assert layer[40, 44 + 10] > layer[40 + 10, 44]


def test_social_layers_follow_the_prediction() -> None:
    cfg = HumanAwareConfig()
    people = np.array([[0.0, 0.0, 1.0, 0.0]])  # walking +x at 1 m/s
    pred = predict_people(people, 0.5, 20)
    layers = social_layers(pred, (40, 400), RES_M, (-2.0, -1.0), cfg)
    assert layers.shape == (15, 40, 400)
    lethal_cols = [np.flatnonzero((lay == 254).any(axis=0)) for lay in layers]
    # layer k covers the person from t = 0.5 k to 0.5 (k + 1): x in [0.5 k, 0.5 (k + 1)]
    for k in (0, 5, 14):
        x_lo = lethal_cols[k].min() * RES_M - 2.0
        x_hi = (lethal_cols[k].max() + 1) * RES_M - 2.0
        assert x_lo == pytest.approx(0.5 * k - 0.3, abs=0.06)
        assert x_hi == pytest.approx(0.5 * (k + 1) + 0.3, abs=0.06)


def test_empty_map_gives_a_straight_path() -> None:
    cfg = HumanAwareConfig()
    plan = plan_timed(np.zeros(SHAPE, np.uint8), RES_M, ORIGIN, GOAL, np.zeros((0, 4)), cfg)
    assert plan.reached_goal
    line = np.linspace(0, 1, 201)[:, None] * GOAL
    assert _hausdorff(plan.timed_path[:, :2], line) < 0.3
    assert np.linalg.norm(plan.states[-1, :2] - GOAL) < cfg.xy_goal_tolerance_m
    assert plan.states[-1, 3] == 0.0 and plan.states[-1, 4] == 0.0  # stopped at the goal
    np.testing.assert_allclose(np.diff(plan.states[:, 5]), cfg.time_resolution_s)
    assert np.all(np.diff(plan.timed_path[:, 2]) >= 0)
    # never faster than max_vel_x: 0.2 m per 0.5 s step
    assert np.hypot(*np.diff(plan.states[:, :2], axis=0).T).max() <= 0.2 + 1e-9


def test_crossing_person_waits_or_detours_in_time() -> None:
    cfg = HumanAwareConfig()
    cost = np.zeros(SHAPE, np.uint8)
    people = np.array([[2.0, -2.5, 0.0, 0.5]])  # crosses y = 0 at t = 5 s, x = 2
    plan = plan_timed(cost, RES_M, ORIGIN, GOAL, people, cfg, inscribed_radius_m=INSCRIBED_M)
    assert plan.reached_goal
    keep_m = cfg.forbidden_radius_m + INSCRIBED_M - np.sqrt(2) * RES_M  # cell discretisation
    assert _person_distance(plan.states, people, cfg).min() >= keep_m
    # planning without the person (time ignored) drives straight through its crossing
    blind = plan_timed(cost, RES_M, ORIGIN, GOAL, np.zeros((0, 4)), cfg)
    assert _person_distance(blind.states, people, cfg).min() < cfg.forbidden_radius_m
    # so the aware plan pays for the person with time: it arrives later
    assert plan.states[-1, 5] > blind.states[-1, 5]


def test_wall_with_a_gap() -> None:
    cfg = HumanAwareConfig()
    cost = np.zeros(SHAPE, np.uint8)
    wall_col = int((5.0 - ORIGIN[0]) / RES_M)
    gap = slice(int((2.0 - ORIGIN[1]) / RES_M), int((3.0 - ORIGIN[1]) / RES_M))
    cost[:, wall_col - 1 : wall_col + 2] = 254
    cost[gap, wall_col - 1 : wall_col + 2] = 0
    plan = plan_timed(cost, RES_M, ORIGIN, GOAL, np.zeros((0, 4)), cfg)
    assert plan.reached_goal
    path = plan.timed_path[:, :2]
    near_wall = np.abs(path[:, 0] - 5.0) < 0.1
    assert near_wall.any()
    assert np.all((path[near_wall, 1] > 2.0) & (path[near_wall, 1] < 3.0))
    cells = np.floor((path - np.array(ORIGIN)) / RES_M).astype(int)
    assert np.all(cost[cells[:, 1], cells[:, 0]] < cfg.lethal_cost)


def test_planning_is_deterministic() -> None:
    cfg = HumanAwareConfig()
    people = np.array([[2.0, -2.5, 0.0, 0.5], [6.0, 1.0, -0.3, 0.0]])
    a = plan_timed(np.zeros(SHAPE, np.uint8), RES_M, ORIGIN, GOAL, people, cfg)
    b = plan_timed(np.zeros(SHAPE, np.uint8), RES_M, ORIGIN, GOAL, people, cfg)
    np.testing.assert_array_equal(a.states, b.states)
    assert a.expansions == b.expansions


def test_expansion_budget_returns_best_partial_path() -> None:
    cfg = dataclasses.replace(HumanAwareConfig(), max_expansions=5)
    plan = plan_timed(np.zeros(SHAPE, np.uint8), RES_M, ORIGIN, GOAL, np.zeros((0, 4)), cfg)
    assert not plan.reached_goal and plan.expansions == 5
    np.testing.assert_allclose(plan.states[0], 0.0)
    assert 1 < plan.states.shape[0] <= 6


def test_generated_scenario_end_to_end(engine, home: Path, tmp_path: Path) -> None:
    from server.data.ingest import ingest_paths
    from server.data.queries import load_scenario
    from server.sim.generate import generate

    [bag] = generate(tmp_path, robot="jackal", bags=1, seconds=20, seed=5, lidar_h_res_deg=4.0)
    [outcome] = ingest_paths([bag], "gen", engine=engine, home=home)
    assert outcome.status == "ingested", outcome.message
    from sqlmodel import Session, select

    from server.db.models import Scenario as ScenarioRow

    with Session(engine) as s:
        row = s.exec(select(ScenarioRow)).first()
    scenario = load_scenario(engine, row.id)
    result = HumanAwarePlanner().plan(scenario, people=[])
    path = result.path_robot
    assert path.ndim == 2 and path.shape[1] == 2 and path.shape[0] >= 2
    np.testing.assert_allclose(path[0], 0.0, atol=1e-9)
    timed = result.layers.timed_path
    assert timed is not None and timed.shape == (path.shape[0], 3)
    assert np.all(np.diff(timed[:, 2]) >= 0)
    assert result.layers.social_layers is not None
    assert result.layers.social_layers.shape[0] == 15
    assert result.status in ("ok", "partial") and (result.status == "ok") == (not result.reason)


def test_people_freeze_at_the_lookahead_unless_released() -> None:
    # a person walking ahead at 1.2 m/s stands, from 7.5 s on, on the goal (9.5 m): lethal for
    # good in ROS (last layer held), passable once the layers past the lookahead are empty
    people = np.array([[0.5, 0.0, 1.2, 0.0]])
    goal = np.array([9.5, 0.0])
    cfg = dataclasses.replace(HumanAwareConfig(), max_expansions=20_000)
    held = plan_timed(np.zeros(SHAPE, np.uint8), RES_M, ORIGIN, goal, people, cfg)
    assert not held.reached_goal
    released = plan_timed(
        np.zeros(SHAPE, np.uint8),
        RES_M,
        ORIGIN,
        goal,
        people,
        dataclasses.replace(cfg, hold_last_layer=False),
    )
    assert released.reached_goal
