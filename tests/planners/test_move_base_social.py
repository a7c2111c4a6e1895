"""move_base_social: move_base + ProxemicLayer from detected people."""

from __future__ import annotations

import numpy as np

from server.planners.base import config_hash
from server.planners.move_base import MoveBasePlanner
from server.planners.move_base_social import MoveBaseSocialConfig, MoveBaseSocialPlanner
from tests.utils.scenarios import make_scenario


def _corridor(person_y_m: float = 0.3) -> object:
    walls = [((-1.0, -1.6), (12.0, -1.6)), ((-1.0, 1.6), (12.0, 1.6))]
    return make_scenario((10.0, 0.0), walls=walls, people=[(5.0, person_y_m, 0.0, 0.0)])


def _clearance(path: np.ndarray, xy: tuple[float, float]) -> float:
    return float(np.hypot(path[:, 0] - xy[0], path[:, 1] - xy[1]).min())


def test_keeps_more_clearance_from_a_person_than_move_base() -> None:
    sc = _corridor()
    plain = MoveBasePlanner().plan(sc)
    social = MoveBaseSocialPlanner().plan(sc)
    assert social.status == "ok"
    assert np.allclose(social.path_robot[0], 0.0) and np.allclose(social.path_robot[-1], [10, 0])
    assert social.layers.people is not None and social.layers.proxemic is not None
    [person] = social.layers.people
    assert np.hypot(person.x_m - 5.0, person.y_m - 0.3) < 0.2
    assert social.layers.proxemic.max() >= 70
    c_plain = _clearance(plain.path_robot, (5.0, 0.3))
    c_social = _clearance(social.path_robot, (5.0, 0.3))
    assert c_social > c_plain + 0.3
    assert c_social > 0.8
    # It passes on the side away from the person, still inside the corridor.
    near = np.abs(social.path_robot[:, 0] - 5.0) < 0.2
    assert (social.path_robot[near, 1] < 0).all()
    assert np.abs(social.path_robot[:, 1]).max() < 1.6


def test_without_people_it_is_move_base() -> None:
    walls = [((-1.0, -1.6), (12.0, -1.6)), ((-1.0, 1.6), (12.0, 1.6))]
    sc = make_scenario((10.0, 0.0), walls=walls)
    social = MoveBaseSocialPlanner().plan(sc)
    assert social.layers.people == () and social.layers.proxemic is not None
    assert not social.layers.proxemic.any()
    np.testing.assert_array_equal(social.path_robot, MoveBasePlanner().plan(sc).path_robot)


def test_deterministic_and_hashable_config() -> None:
    sc = _corridor(-0.4)
    a, b = MoveBaseSocialPlanner().plan(sc), MoveBaseSocialPlanner().plan(sc)
    np.testing.assert_array_equal(a.path_robot, b.path_robot)
    assert MoveBaseSocialPlanner.name == "move_base_social"
    cfg = MoveBaseSocialConfig()
    assert cfg.proxemic_amplitude == 77.0 and cfg.proxemic_covariance == 0.25
    assert config_hash("move_base_social", cfg) != config_hash(
        "move_base_social", MoveBaseSocialConfig(proxemic_factor=0.0)
    )
