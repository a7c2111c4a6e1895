"""The LiDAR people detector: leg/torso persons, rejections, velocity, determinism."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from server.perception.people import PeopleDetectorConfig, Person, detect_people
from tests.utils.scenarios import make_scenario


def _arc_points(
    view_xy: np.ndarray, cx: float, cy: float, r: float, z_levels: list[float], step_deg: float
) -> np.ndarray:
    """Returns of a vertical circle (cx, cy, r) seen from ``view_xy``, one per azimuth and z."""
    rel = np.array([cx, cy]) - view_xy
    d = float(np.hypot(*rel))
    half = np.arcsin(min(r / d, 1.0))
    centre = np.arctan2(rel[1], rel[0])
    step = np.deg2rad(step_deg)
    az = np.arange(np.ceil((centre - half) / step), np.floor((centre + half) / step) + 1) * step
    u = np.column_stack([np.cos(az), np.sin(az)])
    b = u @ rel
    t = b - np.sqrt(np.maximum(b**2 - (d**2 - r**2), 0.0))  # nearer intersection
    xy = view_xy + t[:, None] * u
    return np.vstack(
        [np.column_stack([xy, np.full(len(xy), z), np.ones(len(xy))]) for z in z_levels]
    )


def _legs_and_torso(x: float, y: float, view_xy: np.ndarray) -> np.ndarray:
    legs = [_arc_points(view_xy, x, y + s, 0.07, [0.2, 0.35, 0.5], 0.5) for s in (-0.13, 0.13)]
    torso = _arc_points(view_xy, x, y, 0.2, [1.0, 1.2, 1.4], 0.5)
    return np.vstack([*legs, torso]).astype(np.float32)


def _with_scans(scans: list[np.ndarray]) -> object:
    base = make_scenario((10.0, 0.0), n_scans=len(scans))
    return dataclasses.replace(base, scans_robot=tuple(scans))


def test_leg_and_torso_clusters_make_one_person() -> None:
    sc = _with_scans([_legs_and_torso(6.0, 0.5, np.zeros(2)) for _ in range(20)])
    [p] = detect_people(sc)
    assert np.hypot(p.x_m - 6.0, p.y_m - 0.5) < 0.2
    assert np.hypot(p.vx_mps, p.vy_mps) < 0.05  # the same points every scan: standing


def test_torso_without_legs_or_legs_without_torso_is_no_person() -> None:
    v = np.zeros(2)
    torso_only = _arc_points(v, 6.0, 0.0, 0.2, [1.0, 1.2, 1.4], 0.5).astype(np.float32)
    legs_only = _legs_and_torso(6.0, 0.0, v)
    legs_only = legs_only[legs_only[:, 2] < 0.8]  # a low object at 6 m, beyond legs-only range
    assert detect_people(_with_scans([torso_only] * 20)) == []
    assert detect_people(_with_scans([legs_only] * 20)) == []


def test_standing_person_in_simulated_scans() -> None:
    sc = make_scenario((10.0, 0.0), people=[(5.0, 1.0, 0.0, 0.0)], robot_vx_mps=1.0)
    [p] = detect_people(sc)
    assert isinstance(p, Person)
    assert np.hypot(p.x_m - 5.0, p.y_m - 1.0) < 0.2
    assert np.hypot(p.vx_mps, p.vy_mps) < 0.1
    assert 0.2 <= p.radius_m <= 0.35


@pytest.mark.parametrize("robot", ["jackal", "spot"])
def test_walking_person_velocity_within_0_2(robot: str) -> None:
    sc = make_scenario(
        (10.0, 0.0),
        people=[(6.0, -2.0, -0.3, 1.2)],
        robot=robot,
        robot_vx_mps=0.8,
        h_res_deg=2.0,
    )
    [p] = detect_people(sc)
    assert np.hypot(p.x_m - 6.0, p.y_m + 2.0) < 0.25
    assert np.hypot(p.vx_mps + 0.3, p.vy_mps - 1.2) < 0.2


def test_walls_poles_wide_columns_and_trees_are_rejected() -> None:
    wall = make_scenario((10.0, 0.0), walls=[((4.0, -3.0), (4.0, 3.0)), ((1.0, 2.0), (9.0, 2.0))])
    assert detect_people(wall) == []
    pole = make_scenario((10.0, 0.0), people=[(5.0, 0.5, 0.0, 0.0)], person_radius_m=0.03)
    assert detect_people(pole) == []
    column = make_scenario((10.0, 0.0), people=[(5.0, 0.5, 0.0, 0.0)], person_radius_m=0.6)
    assert detect_people(column) == []
    # A person-sized trunk 5 m tall: beams at 8 m reach z 2.5 m, above any head.
    tree = make_scenario((10.0, 0.0), people=[(8.0, 0.5, 0.0, 0.0)], person_height_m=5.0)
    assert detect_people(tree) == []
    same_but_person = make_scenario((10.0, 0.0), people=[(8.0, 0.5, 0.0, 0.0)])
    assert len(detect_people(same_but_person)) == 1


def test_two_people_are_two_tracks_and_far_ones_are_ignored() -> None:
    sc = make_scenario(
        (10.0, 0.0), people=[(4.0, 1.5, 0.0, 0.0), (7.0, -1.5, 1.0, 0.0), (25.0, 0.0, 0, 0)]
    )
    people = detect_people(sc)
    assert len(people) == 2
    assert people[0].x_m < people[1].x_m  # sorted by distance from the robot
    assert people[1].vx_mps == pytest.approx(1.0, abs=0.2)


def test_no_lidar_and_determinism() -> None:
    sc = make_scenario((10.0, 0.0), people=[(5.0, 1.0, 0.5, 0.5)], robot_vx_mps=1.0)
    assert detect_people(dataclasses.replace(sc, scans_robot=(), scan_dt_s=np.zeros(0))) == []
    assert detect_people(dataclasses.replace(sc, has_lidar=False)) == []
    assert detect_people(sc) == detect_people(sc)


def test_config_validation() -> None:
    with pytest.raises(ValueError, match="leg_z_m"):
        PeopleDetectorConfig(leg_z_m=(0.6, 0.1))
    with pytest.raises(ValueError, match="max_range_m"):
        PeopleDetectorConfig(max_range_m=0.0)
