"""The planner result contract, for every registered planner.

Each planner runs on (a) a scenario with people in it, (b) one without LiDAR and (c) one whose
goal is enclosed by obstacles, and must answer a valid ``PlanResult``: a status in the set, a
finite (N, 2) path that is empty exactly when the plan failed, a reason unless ok, typed layers.
Every answer is scored by the one rule (``score_plan``) and drawn (``render_bev``); the same
planners then go through ``sidewalk plan --png --json`` and ``GET /scenarios/{id}/bev.png`` on
an ingested database: the generated (SYNTHETIC) campus, where people walk, and an odometry-only
bag. bc and hybrid use small checkpoints trained here on that campus.
"""

from __future__ import annotations

import dataclasses
import json
import math
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from sqlalchemy.engine import Engine
from sqlmodel import Session, col, select
from typer.testing import CliRunner

from server.data.scenarios import Scenario
from server.eval.bev import render_bev
from server.eval.evaluate import score_plan
from server.perception.people import Person
from server.planners.base import PLAN_STATUSES, PlanResult
from server.planners.registry import available_planners, make_planner
from tests.conftest import _reset_caches, isolated_database
from tests.learn import TINY, engine_on_copy
from tests.learn.fixtures import learn_root, one_thread  # noqa: F401 (pytest fixtures)
from tests.utils.bags import straight_drive, write_bag
from tests.utils.scenarios import make_scenario

PNG = b"\x89PNG\r\n\x1a\n"
BUILT_IN = {
    "straight_line",
    "move_base",
    "move_base_social",
    "human_aware",
    "cohan",
    "bc",
    "hybrid",
}
PLANNERS = sorted(available_planners())
# Planners that plan around obstacles: an enclosed goal is a failure for them.
OBSTACLE_AWARE = {"move_base", "move_base_social", "human_aware", "cohan"}
PEOPLE_AWARE = {"move_base_social", "human_aware", "cohan"}  # they report the people they saw


def people_scenario() -> Scenario:
    """A standing and a walking person between the robot and the goal."""
    return make_scenario((8.0, 0.0), people=[(4.0, 0.3, 0.0, 0.0), (6.0, -1.5, 0.0, 0.8)])


def no_lidar_scenario() -> Scenario:
    """Odometry only: no scan at all."""
    sc = make_scenario((8.0, 0.0))
    return dataclasses.replace(sc, scans_robot=(), scan_dt_s=np.zeros(0), has_lidar=False)


def enclosed_goal_scenario() -> Scenario:
    """The goal inside a closed 0.6 m-radius ring of obstacle points (seen whole in every scan,
    which one LiDAR could not do: the ring's far side would hide behind its near side)."""
    goal = (1.8, 0.0)
    sc = make_scenario(goal)
    a = np.linspace(0.0, 2 * np.pi, 240, endpoint=False)
    ring = np.column_stack(
        [goal[0] + 0.6 * np.cos(a), goal[1] + 0.6 * np.sin(a), np.full_like(a, 0.5), 0 * a]
    ).astype(np.float32)
    return dataclasses.replace(sc, scans_robot=tuple(ring.copy() for _ in sc.scans_robot))


SCENARIOS = {
    "people": people_scenario,
    "no_lidar": no_lidar_scenario,
    "enclosed_goal": enclosed_goal_scenario,
}


def assert_valid(result: PlanResult, goal_robot: np.ndarray) -> None:
    """What every planner's answer must satisfy, whatever it is."""
    assert isinstance(result, PlanResult)
    assert result.status in PLAN_STATUSES
    path = result.path_robot
    assert path.dtype == np.float64 and path.ndim == 2 and path.shape[1] == 2
    assert np.isfinite(path).all()
    assert result.failed == (result.status == "failed") == (path.shape[0] == 0)
    assert (result.reason == "") == (result.status == "ok"), result.reason
    assert math.isfinite(result.duration_s) and result.duration_s >= 0
    if not result.failed:
        np.testing.assert_allclose(path[0], [0.0, 0.0], atol=1e-6)  # from the robot at t
    if result.status == "ok" and result.layers.hybrid is None and result.layers.checkpoint is None:
        np.testing.assert_allclose(path[-1], goal_robot, atol=0.2)  # geometric: to the goal
    people = result.layers.people
    if people is not None:
        assert isinstance(people, tuple) and all(isinstance(p, Person) for p in people)
        static = result.layers.static_people
        assert static is None or static.shape == (len(people),)


@dataclass
class Trained:
    home: Path
    engine: Engine
    overrides: dict[str, dict[str, Any]]  # per planner (bc, hybrid: their checkpoint)
    scenario_ids: dict[str, int]  # "people": a campus scenario with people; "no_lidar"


@pytest.fixture(scope="module")
def trained(learn_root: Path, tmp_path_factory: pytest.TempPathFactory) -> Iterator[Trained]:  # noqa: F811
    """The prepared campus (copied), a bc and a hybrid checkpoint trained on it, and an
    ingested odometry-only bag; SIDEWALK_HOME points at it for the whole module."""
    from server.data.ingest import ingest_paths
    from server.data.queries import load_scenario
    from server.db.models import Bag, Dataset
    from server.db.models import Scenario as ScenarioRow
    from server.learn.train import train_model
    from server.perception.people import detect_people

    tmp = tmp_path_factory.mktemp("contract")
    home = tmp / "home"
    with pytest.MonkeyPatch.context() as mp, isolated_database(mp):
        mp.setenv("SIDEWALK_HOME", str(home))
        _reset_caches()
        engine = engine_on_copy(home, learn_root)
        bc = train_model("bc", engine=engine, home=home, dataset="campus", config=TINY)
        hybrid = train_model("hybrid", engine=engine, home=home, dataset="campus", config=TINY)
        (tmp / "bags").mkdir()
        bag = write_bag(tmp / "bags" / "A_Jackal_Test_Test_Mon_Dec_14_1.bag", straight_drive(900))
        [o] = ingest_paths([bag], "odom-only", engine=engine, home=home)
        assert o.status == "ingested", o.message
        with Session(engine) as s:
            no_lidar = s.exec(
                select(ScenarioRow.id)
                .join(Bag)
                .join(Dataset)
                .where(Dataset.name == "odom-only")
                .order_by(col(ScenarioRow.k))
            ).first()
            campus_ids = s.exec(
                select(ScenarioRow.id)
                .join(Bag)
                .join(Dataset)
                .where(Dataset.name == "campus")
                .order_by(col(ScenarioRow.id))
            ).all()
        campus = [sid for sid in campus_ids if sid is not None]
        assert no_lidar is not None and not load_scenario(engine, no_lidar).has_lidar
        # The generated campus has pedestrians: the first scenario where the detector sees one.
        with_people = next(
            (sid for sid in campus[:80] if detect_people(load_scenario(engine, sid))), None
        )
        assert with_people is not None, "no campus scenario with a detected person"
        yield Trained(
            home,
            engine,
            {"bc": {"checkpoint": bc.name}, "hybrid": {"checkpoint": hybrid.name}},
            {"people": with_people, "no_lidar": no_lidar},
        )
    _reset_caches()


def test_every_built_in_planner_is_registered() -> None:
    assert set(PLANNERS) >= BUILT_IN


@pytest.mark.parametrize("kind", sorted(SCENARIOS))
@pytest.mark.parametrize("name", PLANNERS)
def test_every_planner_answers_the_contract(
    trained: Trained, name: str, kind: str, tmp_path: Path
) -> None:
    sc = SCENARIOS[kind]()
    result = make_planner(name, trained.overrides.get(name)).plan(sc)
    assert_valid(result, sc.goal_robot)
    if kind == "enclosed_goal" and name in OBSTACLE_AWARE:
        assert result.failed and "no route" in result.reason
    elif name in OBSTACLE_AWARE | {"straight_line", "bc"}:
        assert result.status == "ok", result.reason
    if kind == "people" and name in PEOPLE_AWARE:
        assert result.layers.people, "the detector saw nobody"
    score = score_plan(result, sc.demo_robot)
    assert score["status"] == result.status and score["reason"] == result.reason
    if result.failed:
        assert score["hausdorff"] == math.inf
        assert score["frechet"] is score["ade"] is score["fde"] is None
    else:
        assert math.isfinite(score["hausdorff"]) and score["frechet"] is not None
    out = render_bev(sc, {name: result}, tmp_path / "bev.png", scores={name: score["hausdorff"]})
    assert out.read_bytes()[:8] == PNG


def test_hybrid_takes_the_status_of_the_path_it_chose(trained: Trained) -> None:
    sc = enclosed_goal_scenario()
    ckpt = trained.overrides["hybrid"]
    geometric = make_planner("hybrid", {**ckpt, "threshold": 0.0}).plan(sc)  # always move_base
    learned = make_planner("hybrid", {**ckpt, "threshold": 1.0}).plan(sc)  # BC (p < 1)
    move_base = make_planner("move_base").plan(sc)
    gate = geometric.layers.hybrid
    assert gate is not None and gate.vote == "move_base"
    assert geometric.failed and geometric.reason == move_base.reason
    assert gate.paths["move_base"].shape == (0, 2) and gate.paths["bc"].shape[0] > 1
    assert learned.layers.hybrid is not None and learned.layers.hybrid.vote == "bc"
    assert learned.status == "ok" and learned.path_robot.shape[0] > 1


def test_human_aware_out_of_budget_is_partial_and_scored_as_planned() -> None:
    sc = people_scenario()
    result = make_planner("human_aware", {"max_expansions": 5}).plan(sc)
    assert_valid(result, sc.goal_robot)
    assert result.status == "partial"
    assert "budget of 5 expansions ran out" in result.reason and "m from the goal" in result.reason
    assert np.linalg.norm(result.path_robot[-1] - sc.goal_robot) > 5.0  # stopped short
    score = score_plan(result, sc.demo_robot)
    assert math.isfinite(score["hausdorff"]) and score["hausdorff"] > 5.0  # as planned


# ----------------------------------------------------------------- CLI and API, ingested
runner = CliRunner()


def cli_plan(trained: Trained, sid: int, name: str, *args: str) -> dict[str, Any]:
    from server.cli import app

    sets = [a for k, v in trained.overrides.get(name, {}).items() for a in ("--set", f"{k}={v}")]
    cmd = ["plan", "--scenario", str(sid), "--planner", name, "--json", *sets, *args]
    res = runner.invoke(app, cmd, catch_exceptions=False)
    assert res.exit_code == 0, res.output
    return json.loads(res.stdout)


def assert_valid_json(out: dict[str, Any]) -> None:
    assert out["status"] in PLAN_STATUSES
    assert out["failed"] is (out["status"] == "failed")
    assert (out["reason"] == "") is (out["status"] == "ok")
    if out["failed"]:
        assert out["path_robot"] == [] and out["hausdorff"] is None
        assert out["compliant"] is False
    else:
        assert len(out["path_robot"]) >= 2 and isinstance(out["hausdorff"], float)
        assert out["compliant"] is (out["hausdorff"] <= 1.0)


@pytest.mark.parametrize("where", ["people", "no_lidar"])
@pytest.mark.parametrize("name", PLANNERS)
def test_cli_plan_png_for_every_planner(
    trained: Trained, name: str, where: str, tmp_path: Path
) -> None:
    png = tmp_path / "view.png"
    out = cli_plan(trained, trained.scenario_ids[where], name, "--png", str(png))
    assert_valid_json(out)
    assert out["synthetic"] is (where == "people")  # the campus is generated; the bag is not
    assert png.read_bytes()[:8] == PNG


def test_failed_plan_scores_null_hausdorff_and_is_never_compliant(
    trained: Trained, tmp_path: Path
) -> None:
    # A global_planner whose lethal threshold is 1 finds every cell an obstacle: no plan.
    sid = trained.scenario_ids["people"]
    args = (
        "--set",
        "lethal_cost=1",
        "--set",
        "allow_unknown=false",
        "--png",
        str(tmp_path / "f.png"),
    )
    out = cli_plan(trained, sid, "cohan", *args)
    assert_valid_json(out)
    assert out["status"] == "failed" and out["failed"] is True
    assert out["hausdorff"] is None and out["compliant"] is False and out["path_robot"] == []
    assert out["reason"].startswith("global_planner: the goal cell is an obstacle")
    assert (tmp_path / "f.png").read_bytes()[:8] == PNG
    partial = cli_plan(trained, sid, "human_aware", "--set", "max_expansions=5")
    assert_valid_json(partial)
    assert partial["status"] == "partial" and "budget of 5 expansions" in partial["reason"]
    assert partial["hausdorff"] > 1.0 and partial["compliant"] is False


@pytest.mark.parametrize("where", ["people", "no_lidar"])
def test_bev_png_endpoint_for_every_planner(trained: Trained, where: str) -> None:
    from tests.api.conftest import make_client

    sid = trained.scenario_ids[where]
    with make_client() as client:
        for name in PLANNERS:
            r = client.get(f"/scenarios/{sid}/bev.png", params={"planners": name})
            assert r.status_code == 200, (name, r.text)
            assert r.headers["content-type"] == "image/png" and r.content[:8] == PNG
        everything = {"planners": ",".join(PLANNERS), "layers": "costmap,people,lidar"}
        r = client.get(f"/scenarios/{sid}/bev.png", params=everything)
        assert r.status_code == 200, r.text
        assert r.content[:8] == PNG
