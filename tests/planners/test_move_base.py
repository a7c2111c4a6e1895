"""MoveBasePlanner: navfn global plan on the scenario costmap, failures, local rollout."""

from __future__ import annotations

import dataclasses
from pathlib import Path

import numpy as np
import pytest

from server.planners.base import config_hash
from server.planners.costmap import Costmap
from server.planners.move_base import MoveBaseConfig, MoveBasePlanner, rollout_local
from tests.utils.scenarios import make_scenario

WALLS_WITH_GAP = [((2.0, -3.5), (2.0, -0.4)), ((2.0, 0.6), (2.0, 3.5))]


def test_plan_returns_the_global_plan_with_layers() -> None:
    sc = make_scenario((6.0, 0.0), walls=WALLS_WITH_GAP, people=[(4.0, -1.5, 0.0, 0.8)])
    r = MoveBasePlanner().plan(sc)
    assert r.status == "ok" and r.reason == ""
    assert isinstance(r.layers.costmap, Costmap)
    assert r.layers.potential is not None
    assert r.layers.potential.shape == r.layers.costmap.cost.shape
    np.testing.assert_allclose(r.path_robot[0], [0, 0], atol=1e-9)
    np.testing.assert_allclose(r.path_robot[-1], sc.goal_robot)
    assert -0.4 < np.interp(2.0, r.path_robot[:, 0], r.path_robot[:, 1]) < 0.6
    assert r.duration_s > 0


def test_unreachable_goal_is_a_failure() -> None:
    sc = make_scenario((2.0, 0.0), walls=[((2.0, -3.0), (2.0, 3.0))])
    r = MoveBasePlanner().plan(sc)
    assert r.status == "failed" and r.failed
    assert "goal cell is an obstacle to the planner" in r.reason
    assert r.path_robot.shape == (0, 2)
    assert r.layers.costmap is not None and r.layers.potential is None


def test_same_scenario_twice_gives_identical_arrays() -> None:
    sc = make_scenario((8.0, 2.0), walls=WALLS_WITH_GAP, people=[(4.0, 1.0, 0.3, -0.5)])
    p = MoveBasePlanner()
    a, b = p.plan(sc), p.plan(sc)
    np.testing.assert_array_equal(a.path_robot, b.path_robot)
    assert a.layers.costmap is not None and b.layers.costmap is not None
    np.testing.assert_array_equal(a.layers.costmap.cost, b.layers.costmap.cost)
    np.testing.assert_array_equal(a.layers.potential, b.layers.potential)


def test_config_is_flat_frozen_and_hashable() -> None:
    cfg = MoveBaseConfig()
    assert cfg.obstacle_range_m == 2.5 and cfg.cost_factor == 0.8
    assert all(not dataclasses.is_dataclass(f.type) for f in dataclasses.fields(cfg))
    assert config_hash("move_base", cfg) != config_hash("move_base", MoveBaseConfig(margin_m=4))
    with pytest.raises(ValueError, match="local_planner"):
        MoveBaseConfig(local_planner="teb")  # type: ignore[arg-type]
    with pytest.raises(dataclasses.FrozenInstanceError):
        cfg.margin_m = 1.0  # type: ignore[misc]


@pytest.mark.parametrize("local_planner", ["trajectory", "dwa"])
def test_rollout_follows_the_plan_without_collision(local_planner: str) -> None:
    sc = make_scenario((4.0, 0.0), walls=WALLS_WITH_GAP)
    cfg = MoveBaseConfig(local_planner=local_planner, rollout_s=3.0, vx_samples=6)
    r = MoveBasePlanner(cfg).plan(sc)
    cm = r.layers.costmap
    assert cm is not None
    traj = rollout_local(cm, r.path_robot, cfg)
    assert traj.shape[1] == 3 and 10 < traj.shape[0] <= 61
    assert traj[-1, 0] > 0.8  # made progress along +x
    cells = cm.world_to_cell(traj[:, :2])
    assert cm.cost[cells[:, 1], cells[:, 0]].max() < 253
    dev = np.min(np.linalg.norm(traj[:, None, :2] - r.path_robot[None], axis=2), axis=1)
    assert dev.max() < 0.3
    steps = np.linalg.norm(np.diff(traj[:, :2], axis=0), axis=1)
    assert steps.max() <= cfg.max_vel_x_mps / cfg.controller_frequency_hz + 1e-9


def test_rollout_of_an_empty_plan_stays_put() -> None:
    sc = make_scenario((4.0, 0.0))
    cm = MoveBasePlanner().plan(sc).layers.costmap
    assert cm is not None
    np.testing.assert_array_equal(
        rollout_local(cm, np.zeros((0, 2)), MoveBaseConfig()), [[0, 0, 0]]
    )


def test_real_generated_scenario_end_to_end(engine, home: Path, tmp_path: Path) -> None:
    from sqlmodel import Session, select

    from server.data.ingest import ingest_paths
    from server.data.queries import load_scenario
    from server.db.models import Scenario as ScenarioRow
    from server.sim.generate import generate

    [bag] = generate(
        tmp_path / "gen", robot="jackal", bags=1, seconds=20, seed=5, lidar_h_res_deg=4.0
    )
    [o] = ingest_paths([bag], "gen", engine=engine, home=home)
    assert o.status == "ingested", o.message
    with Session(engine) as s:
        ids = [row.id for row in s.exec(select(ScenarioRow)).all()]
    sc = load_scenario(engine, ids[len(ids) // 2])
    r = MoveBasePlanner().plan(sc)
    cm = r.layers.costmap
    assert cm is not None and (cm.cost == 254).any()  # the LiDAR saw something
    if not r.failed:
        np.testing.assert_allclose(r.path_robot[-1], sc.goal_robot)
        cells = cm.world_to_cell(r.path_robot[1:-1])
        assert cm.cost[cells[:, 1], cells[:, 0]].max() < 253
