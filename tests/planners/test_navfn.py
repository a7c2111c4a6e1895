"""navfn: cost mapping, the quadratic Dijkstra potential and the gradient-descent path."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.spatial.distance import directed_hausdorff

from server.planners.costmap import CostmapConfig, build_costmap, footprint_for, inflate
from server.planners.navfn import (
    POT_HIGH,
    dijkstra_potential,
    global_planner_costs,
    gradient_path,
    navfn_costs,
    plan_on_costmap,
)
from tests.utils.scenarios import make_scenario


def _hausdorff(a: np.ndarray, b: np.ndarray) -> float:
    return max(directed_hausdorff(a, b)[0], directed_hausdorff(b, a)[0])


def _line(goal: np.ndarray, n: int = 200) -> np.ndarray:
    return np.linspace(0.0, 1.0, n)[:, None] * goal[None, :]


def _length(p: np.ndarray) -> float:
    return float(np.linalg.norm(np.diff(p, axis=0), axis=1).sum())


def test_navfn_cost_mapping() -> None:
    c = np.array([0, 1, 5, 10, 100, 252, 253, 254, 255], dtype=np.uint8)
    np.testing.assert_array_equal(navfn_costs(c), [50, 50, 54, 58, 130, 251, 254, 254, 253])
    assert navfn_costs(c, allow_unknown=False)[-1] == 254


def test_global_planner_cost_mapping() -> None:
    c = np.array([0, 50, 67, 68, 251, 252, 253, 254, 255], dtype=np.uint8)
    np.testing.assert_array_equal(
        global_planner_costs(c), [50, 200, 251, 252, 252, 254, 254, 254, 252]
    )


def test_potential_is_zero_at_robot_and_grows_by_neutral_per_cell() -> None:
    costs = np.full((30, 40), 50, dtype=np.uint8)
    pot = dijkstra_potential(costs, (5, 15), (35, 15))
    assert pot[15, 5] == 0.0
    assert pot[15, 6] == 50.0  # first ring: the other axis is POT_HIGH, so ta + hf
    assert pot[16, 6] == pytest.approx(50.0 + 0.704 * 50, rel=1e-6)  # diagonal: quadratic, d = 0
    assert pot[15, 35] < POT_HIGH
    assert (pot[0, :] == POT_HIGH).all() and (pot[:, -1] == POT_HIGH).all()  # border
    # Far along a free row, each extra cell costs ~COST_NEUTRAL (planar wave).
    assert pot[15, 30] - pot[15, 29] == pytest.approx(50.0, rel=0.02)


@pytest.mark.parametrize("goal", [(10.0, 0.0), (7.0, 7.0), (0.0, -10.0)])
def test_empty_map_gives_the_straight_path(goal: tuple[float, float]) -> None:
    sc = make_scenario(goal, n_scans=4)
    cm = build_costmap(sc, CostmapConfig(), footprint_for("jackal"))
    path = plan_on_costmap(cm, sc.goal_robot)
    assert path is not None
    np.testing.assert_allclose(path[0], [0.0, 0.0], atol=1e-9)
    np.testing.assert_allclose(path[-1], sc.goal_robot)
    assert _hausdorff(path, _line(sc.goal_robot)) < 0.1
    steps = np.linalg.norm(np.diff(path[:-1], axis=0), axis=1)
    assert np.median(steps) == pytest.approx(0.025, rel=0.01)  # pathStep 0.5 cell
    assert steps.max() <= 0.05 * 1.5  # the final hop to the wave origin can be a full cell


def test_oblique_free_space_path_bends_as_navfn_does() -> None:
    # navfn's push test (pot[k] > pot[n] + cost/sqrt2) drops small corrections that come from
    # the larger neighbour, so off-axis potentials run high and oblique paths bend towards
    # the axes/diagonals: 0.60 m off the line for a (10, 3) goal. Faithful, so pinned here.
    sc = make_scenario((10.0, 3.0), n_scans=4)
    path = plan_on_costmap(
        build_costmap(sc, CostmapConfig(), footprint_for("jackal")), sc.goal_robot
    )
    assert path is not None
    assert 0.3 < _hausdorff(path, _line(sc.goal_robot)) < 0.8


def test_path_goes_through_the_gap_in_a_wall() -> None:
    walls = [((2.0, -3.5), (2.0, -0.2)), ((2.0, 0.8), (2.0, 3.5))]  # gap y in (-0.2, 0.8)
    sc = make_scenario((6.0, -1.5), walls=walls)
    cm = build_costmap(sc, CostmapConfig(), footprint_for("jackal"))
    path = plan_on_costmap(cm, sc.goal_robot)
    assert path is not None
    y_at_wall = np.interp(2.0, path[:, 0], path[:, 1])
    assert -0.2 + 0.265 < y_at_wall < 0.8 - 0.265  # through the gap, clear of the inscribed zone
    cells = cm.world_to_cell(path)
    assert cm.cost[cells[:, 1], cells[:, 0]].max() < 253


def test_lethal_goal_fails() -> None:
    sc = make_scenario((2.0, 0.0), walls=[((2.0, -3.0), (2.0, 3.0))])
    cm = build_costmap(sc, CostmapConfig(), footprint_for("jackal"))
    assert plan_on_costmap(cm, sc.goal_robot) is None


def test_enclosed_goal_fails_and_descent_on_infinite_potential_is_empty() -> None:
    costs = np.full((20, 20), 50, dtype=np.uint8)
    costs[8:13, 8] = costs[8:13, 12] = costs[8, 8:13] = costs[12, 8:13] = 254
    pot = dijkstra_potential(costs, (3, 3), (10, 10))
    assert pot[10, 10] == POT_HIGH
    assert gradient_path(pot, costs, (3, 3), (10, 10)).shape == (0, 2)


def _mcp_path(costs: np.ndarray, start: tuple[int, int], goal: tuple[int, int]) -> np.ndarray:
    graph = pytest.importorskip("skimage.graph")
    c = costs.astype(np.float64)
    c[c >= 254] = np.inf
    c[0, :] = c[-1, :] = c[:, 0] = c[:, -1] = np.inf
    mcp = graph.MCP_Geometric(c)
    mcp.find_costs([start[::-1]], [goal[::-1]])
    return np.asarray(mcp.traceback(goal[::-1]), dtype=np.float64)[:, ::-1]


def test_path_length_matches_mcp_geometric_where_8_connectivity_is_exact() -> None:
    # Wall with a gap, start and goal placed so the best route is axis/diagonal segments.
    costs = np.full((80, 120), 50, dtype=np.uint8)
    costs[:30, 60] = costs[50:, 60] = 254
    lethal = np.where(costs == 254, 254, 0).astype(np.uint8)
    costs = navfn_costs(inflate(lethal, 0.05, 0.265, 0.3, 10.0))
    start, goal = (20, 40), (100, 40)
    pot = dijkstra_potential(costs, start, goal)
    ours = gradient_path(pot, costs, start, goal)
    theirs = _mcp_path(costs, start, goal)
    assert _length(ours) == pytest.approx(_length(theirs), rel=0.02)
    assert _hausdorff(ours, theirs) < 3.0


def test_path_length_vs_mcp_geometric_on_random_obstacles() -> None:
    rng = np.random.default_rng(3)
    lethal = np.zeros((160, 160), dtype=np.uint8)
    for _ in range(25):
        r, c = rng.integers(20, 140, size=2)
        lethal[r : r + 6, c : c + 6] = 254
    costs = navfn_costs(inflate(lethal, 0.05, 0.265, 0.3, 10.0))
    start, goal = (10, 10), (150, 148)
    ours = gradient_path(dijkstra_potential(costs, start, goal), costs, start, goal)
    theirs = _mcp_path(costs, start, goal)
    # An 8-connected path is up to 1/cos(22.5 deg) = 8.2 % longer than a smooth one; navfn's
    # any-angle descent is shorter, never longer than 2 % beyond the grid path.
    assert _length(theirs) / 1.0824 <= _length(ours) <= 1.02 * _length(theirs)
    assert _hausdorff(ours, theirs) < 15.0  # same corridor (cells)


def test_deterministic() -> None:
    sc = make_scenario((8.0, 1.0), walls=[((2.0, -1.0), (2.0, 1.5))], people=[(4, 0, 0.5, 0)])
    cfg, fp = CostmapConfig(), footprint_for("jackal")
    a = plan_on_costmap(build_costmap(sc, cfg, fp), sc.goal_robot)
    b = plan_on_costmap(build_costmap(sc, cfg, fp), sc.goal_robot)
    assert a is not None and b is not None
    np.testing.assert_array_equal(a, b)
