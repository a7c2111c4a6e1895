"""The straight-line baseline and the planner registry."""

from __future__ import annotations

import numpy as np
import pytest

from server.planners.base import config_hash
from server.planners.registry import PlannerError, available_planners, make_planner, parse_set
from server.planners.straight_line import StraightLineConfig, straight_line


def test_straight_line_spacing_and_ends() -> None:
    path = straight_line(np.array([3.0, 4.0]), 0.05)
    np.testing.assert_allclose(path[0], [0, 0])
    np.testing.assert_allclose(path[-1], [3, 4])
    steps = np.linalg.norm(np.diff(path, axis=0), axis=1)
    assert steps.max() <= 0.05 + 1e-12
    assert len(path) == 101


def test_registered_through_entry_points() -> None:
    assert "straight_line" in available_planners()
    p = make_planner("straight_line", {"spacing_m": "0.1"})
    assert p.config == StraightLineConfig(spacing_m=0.1)


def test_bad_parameters_are_explained() -> None:
    with pytest.raises(PlannerError, match="unknown planner 'nope'.*straight_line"):
        make_planner("nope")
    with pytest.raises(PlannerError, match="no parameter.*spacing"):
        make_planner("straight_line", {"spacing": "1"})
    with pytest.raises(PlannerError, match="spacing_m must be >= 0.005 m"):
        make_planner("straight_line", {"spacing_m": "-1"})
    # Too fine to answer (10^8 points for a 10 m goal) is refused, not attempted.
    with pytest.raises(PlannerError, match=r"spacing_m must be >= 0.005 m \(got 1e-07\)"):
        make_planner("straight_line", {"spacing_m": 1e-7})
    with pytest.raises(PlannerError, match="resolution_m must be >= 0.01 m"):
        make_planner("move_base", {"resolution_m": 1e-4})
    with pytest.raises(PlannerError, match="spacing_m must be 0 or >= 0.005 m"):
        make_planner("bc", {"spacing_m": 1e-6})
    with pytest.raises(PlannerError, match="cannot read 'abc'"):
        make_planner("straight_line", {"spacing_m": "abc"})
    with pytest.raises(PlannerError, match="key=value"):
        parse_set(["spacing_m"])


def test_config_file(tmp_path) -> None:  # noqa: ANN001
    f = tmp_path / "p.yaml"
    f.write_text("straight_line:\n  spacing_m: 0.2\n")
    assert make_planner("straight_line", config_file=f).config.spacing_m == 0.2


def test_config_hash_tracks_parameters() -> None:
    a = config_hash("straight_line", StraightLineConfig())
    assert a == config_hash("straight_line", StraightLineConfig(spacing_m=0.05))
    assert a != config_hash("straight_line", StraightLineConfig(spacing_m=0.1))


def test_densify_path_keeps_vertices_and_bounds_spacing() -> None:
    from server.planners.base import densify_path

    path = np.array([[0.0, 0.0], [1.0, 0.0], [1.0, 0.33], [3.0, 2.0]])
    dense = densify_path(path, 0.05)
    steps = np.linalg.norm(np.diff(dense, axis=0), axis=1)
    assert steps.max() <= 0.05 + 1e-12 and steps.min() > 0
    for v in path:  # every original vertex is still there
        assert np.min(np.linalg.norm(dense - v, axis=1)) < 1e-12
    np.testing.assert_array_equal(densify_path(path, 0.0), path)
