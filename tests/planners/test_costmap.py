"""costmap_2d rebuilt from scenario LiDAR: obstacle layer, inflation values, footprints."""

from __future__ import annotations

import numpy as np
import pytest

from server.planners.costmap import (
    Costmap,
    CostmapConfig,
    build_costmap,
    costmap_window,
    footprint_for,
    inflate,
    inflation_cost,
    obstacle_layer,
)
from tests.utils.scenarios import make_scenario

D_M = np.array([0.35, 0.40, 0.46, 0.50, 0.55])


@pytest.mark.parametrize(
    ("r_i", "expected"),
    [(0.30, [152, 92, 50, 34, 20]), (0.451, [253, 253, 230, 154, 93])],
)
def test_inflation_cost_matches_reference_table(r_i: float, expected: list[int]) -> None:
    np.testing.assert_array_equal(inflation_cost(D_M, r_i, 10.0), expected)
    assert inflation_cost(0.0, r_i, 10.0) == 254


def test_inflate_seeds_only_lethal_and_cuts_off_abruptly() -> None:
    grid = np.zeros((41, 41), dtype=np.uint8)
    grid[20, 20] = 254
    grid[5, 5] = 200  # a soft cost is never a seed
    out = inflate(grid, 0.05, 0.30, 0.55, 10.0)
    assert out[20, 20] == 254
    assert out[20, 25] == 253  # 0.25 m <= r_i
    assert out[20, 26] == 251  # 6 cells * 0.05 = 0.30000000000000004 > r_i, as in C
    assert out[20, 27] == 152  # 0.35 m
    assert out[20, 31] == 20  # 0.55 m = cellDistance(0.55) = 11 cells
    assert out[20, 32] == 0  # beyond: nothing written
    assert out[20 + 3, 20 + 4] == inflation_cost(0.25, 0.30, 10.0)  # exact Euclidean (5 cells)
    assert out[5, 5] == 200 and out[5, 6] == 0


def test_unknown_cells_only_take_inscribed_or_lethal() -> None:
    grid = np.full((21, 21), 255, dtype=np.uint8)
    grid[10, 10] = 254
    out = inflate(grid, 0.05, 0.10, 0.5, 10.0)
    assert out[10, 12] == 253 and out[10, 16] == 255


def test_footprints_per_reference() -> None:
    jackal = footprint_for("jackal")
    assert jackal.inscribed_radius_m == pytest.approx(0.265)
    assert jackal.circumscribed_radius_m == pytest.approx(np.hypot(0.31, 0.265))
    spot = footprint_for("spot", padding_m=0.0)
    assert spot.inscribed_radius_m == pytest.approx(0.25)
    assert spot.circumscribed_radius_m == pytest.approx(0.604, abs=1e-3)
    with pytest.raises(ValueError, match="no footprint"):
        footprint_for("roomba")


def test_window_holds_start_and_goal_on_a_grid_aligned_origin() -> None:
    cfg = CostmapConfig()
    origin, shape = costmap_window(np.array([10.0, -4.0]), cfg)
    cm = Costmap(np.zeros(shape, dtype=np.uint8), cfg.resolution_m, origin)
    cells = cm.world_to_cell(np.array([[0.0, 0.0], [10.0, -4.0], [-2.9, 2.9], [12.9, -6.9]]))
    assert cm.contains(cells).all()
    assert not cm.contains(cm.world_to_cell(np.array([[-3.1, 0.0]]))).any()
    np.testing.assert_allclose(cm.cell_to_world(cm.world_to_cell(np.zeros((1, 2)))), [[0.025] * 2])


def _cost_at(cm: Costmap, x: float, y: float) -> int:
    c = cm.world_to_cell(np.array([[x, y]]))[0]
    return int(cm.cost[c[1], c[0]])


def test_wall_is_lethal_and_cells_behind_are_not_cleared() -> None:
    cfg = CostmapConfig(track_unknown_space=True)
    sc = make_scenario((6.0, 0.0), walls=[((1.5, -3.0), (1.5, 3.0))])
    origin, shape = costmap_window(sc.goal_robot, cfg)
    grid = obstacle_layer(sc, cfg, origin, shape)
    cm = Costmap(grid, cfg.resolution_m, origin)
    assert _cost_at(cm, 1.5, 0.0) == 254
    assert _cost_at(cm, 1.5, 1.0) == 254
    assert _cost_at(cm, 1.0, 0.0) == 0  # ray traced free in front
    assert _cost_at(cm, 2.0, 0.0) == 255  # behind the wall: never seen
    assert _cost_at(cm, 1.5, 2.5) == 255  # wall hit beyond obstacle_range (2.9 m) not marked


def test_ground_and_overhead_points_are_filtered() -> None:
    sc = make_scenario((6.0, 0.0))  # only ground returns
    cm = build_costmap(sc, CostmapConfig(), footprint_for("jackal"))
    assert cm.cost.max() == 0


def test_moved_person_leaves_no_ghost_where_rays_clear() -> None:
    # A person crossing in front at 1 m/s: early positions are re-seen as free by later rays.
    sc = make_scenario((6.0, 0.0), people=[(1.5, 0.8, 0.0, 1.0)], walls=[((4.0, -3), (4.0, 3))])
    cfg = CostmapConfig()
    origin, shape = costmap_window(sc.goal_robot, cfg)
    grid = obstacle_layer(sc, cfg, origin, shape)
    cm = Costmap(grid, cfg.resolution_m, origin)
    near_now = [
        _cost_at(cm, 1.5 - 0.25 + dx, 0.8 + dy)
        for dx in (-0.05, 0, 0.05)
        for dy in (-0.05, 0, 0.05)
    ]
    assert max(near_now) == 254  # the person's current front surface
    # 1.5 s ago the person stood at y = -0.7: that spot was cleared by later rays to the wall.
    ghost = grid[
        cm.world_to_cell(np.array([[1.25, -0.7]]))[0][1] - 2 : cm.world_to_cell(
            np.array([[1.25, -0.7]])
        )[0][1]
        + 3,
        cm.world_to_cell(np.array([[1.25, -0.7]]))[0][0] - 2 : cm.world_to_cell(
            np.array([[1.25, -0.7]])
        )[0][0]
        + 3,
    ]
    assert ghost.max() == 0
    without_clearing = obstacle_layer(sc, CostmapConfig(clearing=False), origin, shape)
    c = cm.world_to_cell(np.array([[1.25, -0.7]]))[0]
    assert without_clearing[c[1] - 2 : c[1] + 3, c[0] - 2 : c[0] + 3].max() == 254  # ghost


def test_build_costmap_inflates_and_max_combines_extra_layers() -> None:
    sc = make_scenario((6.0, 0.0), walls=[((1.5, -3.0), (1.5, 3.0))])
    cfg = CostmapConfig()
    fp = footprint_for("jackal")
    base = build_costmap(sc, cfg, fp)
    assert _cost_at(base, 1.5 - 0.2, 0.0) == 253  # within the 0.265 m inscribed radius
    assert 0 < _cost_at(base, 1.5 - 0.29, 0.0) < 253
    assert _cost_at(base, 0.0, 0.0) == 0
    soft = np.zeros_like(base.cost)
    soft[:, :10] = 77
    soft[0, 0] = 255  # skipped by updateWithMax
    combined = build_costmap(sc, cfg, fp, extra_layers=[soft])
    assert combined.cost[5, 5] == 77 and combined.cost[0, 0] == 0
    np.testing.assert_array_equal(combined.cost[:, 10:], base.cost[:, 10:])
    with pytest.raises(ValueError, match="shape"):
        build_costmap(sc, cfg, fp, extra_layers=[np.zeros((3, 3), dtype=np.uint8)])
