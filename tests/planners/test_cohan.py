"""CoHAN: human layers against planners.md §4.2, and the global plan around a static person."""

from __future__ import annotations

import numpy as np
import pytest

from server.data.scenarios import Scenario
from server.perception.people import Person
from server.planners.cohan import CohanConfig, CohanPlanner, filter_people_from_scans
from server.planners.costmap import Costmap, CostmapConfig, build_costmap, footprint_for
from server.planners.human_layers import (
    HUMAN_VISIBILITY_LAYER,
    STATIC_HUMAN_LAYER,
    apply_human_layers,
    human_layer_cost,
    human_layer_value,
)
from server.planners.navfn import global_planner_costs, plan_on_costmap


def _scenario(scans: tuple[np.ndarray, ...] = (), goal=(10.0, 0.0)) -> Scenario:
    goal = np.asarray(goal, dtype=np.float64)
    return Scenario(
        id=None,
        bag_id=None,
        robot="jackal",
        t_s=2.0,
        t_ns=2_000_000_000,
        pose_odom=np.zeros(3),
        goal_odom=goal.copy(),
        goal_robot=goal,
        demo_robot=np.vstack([np.zeros(2), goal]),
        odom_history_robot=np.array([[-0.1, -0.05, 0.0, 0.0, 0.5], [0.0, 0.0, 0.0, 0.0, 0.5]]),
        scans_robot=scans,
        scan_dt_s=np.zeros(len(scans)),
        has_lidar=bool(scans),
        history_s=2.0,
    )


def _clearance(path: np.ndarray, xy: tuple[float, float]) -> float:
    return float(np.linalg.norm(path - np.asarray(xy)[None, :], axis=1).min())


@pytest.mark.parametrize(
    ("layer", "expected"),
    [(STATIC_HUMAN_LAYER, [150, 138, 107, 71]), (HUMAN_VISIBILITY_LAYER, [254, 233, 181, 120])],
)
def test_layer_values_match_the_spec_table(layer, expected) -> None:
    val = human_layer_value(np.array([0.0, 0.5, 1.0, 1.25]), layer.amplitude, layer.radius_m)
    assert val.astype(np.uint8).tolist() == expected
    # Cut-off where d^2 + 2 var ln(max(d, 1)) = radius^2 (~1.254 m), never the box edge 1.5 m.
    cut = human_layer_value(np.array([1.253, 1.256, 1.4]), layer.amplitude, layer.radius_m)
    assert np.isfinite(cut[0]) and np.isnan(cut[1:]).all()


def test_layer_grid_samples_the_box_like_the_cpp() -> None:
    res, origin, shape = 0.05, (-1.0, -3.0), (120, 160)
    h = np.array([[2.0, 0.0]])
    grid = human_layer_cost(shape, res, origin, h, np.array([0.0]), STATIC_HUMAN_LAYER)
    # Box origin h - 1.5 lies on a cell corner here, so samples are the cell centres.
    xs = origin[0] + (np.arange(shape[1]) + 0.5) * res
    ys = origin[1] + (np.arange(shape[0]) + 0.5) * res
    d = np.hypot(xs[None, :] - 2.0, ys[:, None])
    val = human_layer_value(d, 150.0, 1.5)
    in_box = (np.abs(xs[None, :] - 2.0) < 1.5) & (np.abs(ys[:, None]) < 1.5)
    want = np.where(in_box & np.isfinite(val), np.nan_to_num(val), 0).astype(np.uint8)
    assert np.array_equal(grid, want)
    assert grid.max() == 149  # (uchar) of 150 exp(-0.025^2 * 2 / 3): no sample sits on the human
    marked = d[grid > 0]
    assert marked.max() == pytest.approx(1.254, abs=0.03)


def test_visibility_layer_marks_only_behind_the_human() -> None:
    res, origin, shape = 0.05, (-1.0, -3.0), (120, 160)
    grid = human_layer_cost(
        shape, res, origin, np.array([[2.0, 0.0]]), np.array([0.0]), HUMAN_VISIBILITY_LAYER
    )  # heading +x: "behind" is x < 2
    xs = origin[0] + (np.arange(shape[1]) + 0.5) * res
    assert grid[:, xs > 2.0].max() == 0
    assert grid[:, (xs < 2.0) & (xs > 1.0)].max() > 200


def test_layers_are_max_combined_after_inflation_and_skip_unknown() -> None:
    master = np.zeros((60, 60), dtype=np.uint8)
    master[30, 40] = 253  # an inscribed cell stays 253 under the 150 peak
    master[31, 30] = 255  # unknown cells are never written
    cm = Costmap(master, 0.05, (0.0, 0.0))
    out, layer = apply_human_layers(
        cm, np.array([[1.5, 1.5]]), np.array([0.0]), (STATIC_HUMAN_LAYER,)
    )
    assert out.cost[30, 40] == 253 and out.cost[31, 30] == 255
    assert out.cost[30, 30] == layer[30, 30] > 140
    assert cm.cost[30, 30] == 0  # input untouched


def test_only_static_people_are_marked() -> None:
    sc = _scenario()
    moving = [Person(4.0, 0.5, -1.0, 0.0, 0.25)]
    res = CohanPlanner().plan(sc, people=moving)
    assert res.layers.human_layers is not None and res.layers.human_layers.max() == 0
    still = [Person(4.0, 0.5, 0.0, 0.0, 0.25)]
    marked = CohanPlanner().plan(sc, people=still).layers
    assert marked.human_layers is not None and marked.human_layers.max() > 140
    assert marked.people == tuple(still) and marked.static_people is not None
    assert marked.static_people.tolist() == [True]


def test_empty_map_gives_a_straight_plan() -> None:
    res = CohanPlanner().plan(_scenario(), people=[])
    path = res.path_robot
    assert res.status == "ok" and res.reason == ""
    assert np.allclose(path[0], 0.0) and np.allclose(path[-1], [10.0, 0.0])
    assert np.abs(path[:, 1]).max() < 0.05


def test_static_person_beside_the_corridor_gets_more_clearance() -> None:
    # Walls 1.6 m either side near the start make a corridor; a person stands 0.5 m off its axis.
    x = np.arange(0.5, 2.4, 0.05)
    walls = np.vstack(
        [
            np.column_stack([x, np.full_like(x, s), np.full_like(x, 0.5), np.zeros_like(x)])
            for s in (-1.6, 1.6)
        ]
    )
    sc = _scenario((walls.astype(np.float32),))
    person = (3.0, 0.5)
    people = [Person(*person, 0.0, 0.0, 0.25)]
    cohan = CohanPlanner().plan(sc, people=people)
    plain_map = build_costmap(sc, CostmapConfig(), footprint_for("jackal"))
    plain = plan_on_costmap(plain_map, sc.goal_robot, costs_fn=global_planner_costs)
    assert plain is not None and cohan.status == "ok"
    assert (plain_map.cost == 254).any()  # the walls are in the map
    assert _clearance(plain, person) < 0.6
    assert _clearance(cohan.path_robot, person) > _clearance(plain, person) + 0.5


def test_plan_is_deterministic_and_reports_layers() -> None:
    sc = _scenario()
    people = [Person(3.0, -0.4, 0.0, 0.0, 0.25)]
    a = CohanPlanner().plan(sc, people=people)
    b = CohanPlanner().plan(sc, people=people)
    assert np.array_equal(a.path_robot, b.path_robot)
    assert {"costmap", "people", "human_layers"} <= set(a.layers.names())
    assert a.layers.hateb_robot_band is None  # local_optimisation defaults to False


def test_local_optimisation_adds_the_hateb_band() -> None:
    sc = _scenario()
    people = [Person(2.5, 0.3, -0.8, 0.0, 0.25)]
    res = CohanPlanner(CohanConfig(local_optimisation=True)).plan(sc, people=people)
    band = res.layers.hateb_robot_band
    assert band is not None and band.shape[1] == 4 and np.allclose(band[0, :3], 0.0)
    bands = res.layers.hateb_human_bands
    assert bands is not None and len(bands) == 1  # the moving person got a band
    assert np.linalg.norm(band[-1, :2] - [3.0, 0.0]) < 1e-6  # ends 3 m along the plan


def test_human_filter_drops_the_points_a_person_hides() -> None:
    person = np.array([[2.0, 0.0, 0.0, 0.0]])
    body = np.array([[1.8, 0.0, 1.0, 0.0], [1.85, 0.1, 0.5, 0.0]])  # on the person
    behind = np.array([[5.0, 0.05, 0.5, 0.0]])  # in its shadow
    beside = np.array([[2.0, 1.0, 0.5, 0.0], [1.0, 0.0, 0.5, 0.0]])  # off the wedge, in front
    pts = np.vstack([body, behind, beside]).astype(np.float32)
    out = filter_people_from_scans(_scenario((pts,)), person, 0.4)
    assert np.array_equal(out.scans_robot[0], pts[3:])
