"""Playback along a bag: votes -> switch -> executed path scored, stored in one transaction."""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass
from pathlib import Path
from typing import ClassVar

import numpy as np
import pytest
import torch
from sqlmodel import Session, select

import server.planners.registry as registry
from server.data.bag_arrays import BagArrays
from server.data.ingest import ingest_paths
from server.data.scenarios import Scenario, build_scenario
from server.db.models import Bag, PlaybackRun, PlaybackStep
from server.db.models import Scenario as ScenarioRow
from server.eval.hausdorff import hausdorff
from server.learn.bev import BEVConfig
from server.learn.checkpoints import (
    CHECKPOINT_FORMAT,
    content_hash,
    net_payload,
    register,
    save_file,
)
from server.learn.hybrid_planner import HybridPlanner
from server.learn.models import ModelSpec, make_net
from server.learn.playback import PlaybackError, playback, playback_summary
from server.learn.switching import SwitchingConfig
from server.planners.base import HybridVote, PlanLayers, PlanResult
from tests.data.test_ingest import lidar_bag

# Raw votes per scenario (then "m" to the end) and what n=5, r=0.6 makes of them: bc from
# step 4 (3 of 5), back at step 8 (3 of 5 for move_base), the stray "b" at 10 ignored.
VOTES = "mmbbbbmmmmbm"
ACTIVE = "mmmmbbbbmmmm"
OFFSET_M = 1.5  # the scripted BC path is the demonstration shifted left by this


class ScriptedPlanner:
    """A stand-in for the hybrid: a fixed vote sequence, the demonstration as the move_base
    path and the demonstration shifted by ``offset_m`` as the BC path."""

    name: ClassVar[str] = "scripted"

    @dataclass(frozen=True)
    class Config:
        votes: str = VOTES  # "m" / "b" per call, then "m"
        offset_m: float = OFFSET_M  # m, lateral shift of the BC path
        fail_at: int = -1  # raise on this call (0-based); -1 never
        empty_bc: bool = False  # BC returns no path (a failed plan)

    def __init__(self, config: ScriptedPlanner.Config | None = None) -> None:
        self.config = config or self.Config()
        self.calls = 0

    def plan(self, scenario: Scenario) -> PlanResult:
        i, self.calls = self.calls, self.calls + 1
        if i == self.config.fail_at:
            msg = f"scripted failure at call {i}"
            raise RuntimeError(msg)
        vote = "bc" if i < len(self.config.votes) and self.config.votes[i] == "b" else "move_base"
        demo = scenario.demo_robot
        bc = np.zeros((0, 2)) if self.config.empty_bc else demo + [0.0, self.config.offset_m]
        paths = {"move_base": demo.copy(), "bc": bc}
        gate = HybridVote(vote=vote, paths=paths, p_compliant=0.1 if vote == "bc" else 0.9)
        if paths[vote].shape[0] == 0:
            return PlanResult.failure("scripted: no BC path", 0.0, PlanLayers(hybrid=gate))
        return PlanResult(paths[vote], 0.0, layers=PlanLayers(hybrid=gate))


class NoVotePlanner:
    """A plain planner: a path and no layers."""

    name: ClassVar[str] = "no_vote"

    @dataclass(frozen=True)
    class Config:
        only_move_base: bool = False  # give layers with a vote but only one path
        vote: str = ""  # give both paths and this vote

    def __init__(self, config: NoVotePlanner.Config | None = None) -> None:
        self.config = config or self.Config()

    def plan(self, scenario: Scenario) -> PlanResult:
        layers = PlanLayers()
        if self.config.only_move_base:
            gate = HybridVote(vote="move_base", paths={"move_base": scenario.demo_robot})
            layers = PlanLayers(hybrid=gate)
        if self.config.vote:
            paths = {"move_base": scenario.demo_robot, "bc": scenario.demo_robot}
            layers = PlanLayers(hybrid=HybridVote(vote=self.config.vote, paths=paths))
        return PlanResult(scenario.demo_robot, 0.0, layers=layers)


@pytest.fixture
def planners(monkeypatch: pytest.MonkeyPatch) -> None:
    found = {"scripted": ScriptedPlanner, "no_vote": NoVotePlanner}
    monkeypatch.setattr(registry, "planner_class", found.__getitem__)


@pytest.fixture
def bag_id(engine, home: Path, tmp_path: Path) -> int:
    """An ingested 18 s straight drive (1 m/s) with a wall 3.5 m ahead in every scan."""
    bag = lidar_bag(tmp_path / "A_Jackal_Test_Test_Mon_Dec_14_1.bag", n_odom=900)
    [o] = ingest_paths([bag], "d", engine=engine, home=home)
    assert o.status == "ingested", o.message
    assert o.n_scenarios >= len(VOTES)
    assert o.bag_id is not None
    return o.bag_id


def stored(engine) -> tuple[list[PlaybackRun], list[tuple[PlaybackStep, int]]]:
    with Session(engine) as s:
        runs = list(s.exec(select(PlaybackRun)).all())
        steps = s.exec(
            select(PlaybackStep, ScenarioRow.k)
            .join(ScenarioRow, ScenarioRow.id == PlaybackStep.scenario_id)
            .order_by(PlaybackStep.run_id, ScenarioRow.k)
        ).all()
        return runs, [(st, k) for st, k in steps]


def test_playback_stores_switched_steps_and_executed_hausdorff(
    engine, home: Path, bag_id: int, planners: None
) -> None:
    calls: list[tuple[int, int]] = []
    run_id = playback(
        engine, home, bag_id, planner="scripted", progress=lambda d, t: calls.append((d, t))
    )
    runs, steps = stored(engine)
    n = len(steps)
    assert [r.id for r in runs] == [run_id] and runs[0].bag_id == bag_id
    assert runs[0].planner == "scripted"
    assert runs[0].config["switching"] == dataclasses.asdict(SwitchingConfig())
    assert runs[0].config["planner_config"] == dataclasses.asdict(ScriptedPlanner.Config())
    assert calls == [(i, n) for i in range(n + 1)]
    # One step per scenario, in k order, at the scenarios' times.
    assert [k for _, k in steps] == list(range(n))
    t_s = np.array([st.t_s for st, _ in steps])
    np.testing.assert_allclose(np.diff(t_s), 0.5, atol=0.021)  # stride, snapped to 50 Hz odom
    votes = VOTES + "m" * (n - len(VOTES))
    active = ACTIVE + "m" * (n - len(ACTIVE))
    name = {"m": "move_base", "b": "bc"}
    assert [st.vote for st, _ in steps] == [name[v] for v in votes]
    assert [st.active for st, _ in steps] == [name[a] for a in active]
    assert [st.p_compliant for st, _ in steps] == [0.1 if v == "b" else 0.9 for v in votes]
    assert not any(st.override for st, _ in steps)  # the wall stays 3.5 m ahead
    # The executed path is scored, not the voted one: at step 3 the vote is bc but move_base
    # (the demonstration itself) runs; at steps 6-7 the vote is move_base but bc runs.
    h = np.array([st.hausdorff for st, _ in steps])
    expected = np.array([OFFSET_M if a == "b" else 0.0 for a in active])
    np.testing.assert_allclose(h, expected, atol=1e-9)

    summary = playback_summary(engine, run_id)
    assert summary["n_steps"] == n
    assert summary["n_switches"] == 2
    assert summary["n_override_steps"] == 0 and summary["n_override_episodes"] == 0
    assert summary["time_share"]["bc"] == pytest.approx(4 / n, abs=0.01)
    assert sum(summary["time_share"].values()) == pytest.approx(1.0)
    assert summary["mean_hausdorff"] == pytest.approx({"move_base": 0.0, "bc": OFFSET_M})
    assert summary["per_planner"]["bc"]["pct_compliant"] == 0.0
    assert summary["per_planner"]["move_base"]["pct_compliant"] == 100.0
    assert summary["n_vote_disagreements"] == 5  # steps 2, 3, 6, 7 and the stray 10


def test_safety_override_measured_from_the_footprint(
    engine, home: Path, bag_id: int, planners: None
) -> None:
    # The wall is ~3.4-3.5 m from base_link, ~3.2 m beyond the Jackal's inscribed radius.
    cfg = SwitchingConfig(safety_distance_m=3.3)
    run_id = playback(engine, home, bag_id, planner="scripted", switching=cfg)
    steps = [st for st, _ in stored(engine)[1] if st.run_id == run_id]
    assert all(st.override and st.active == "move_base" for st in steps)
    assert all(st.hausdorff == pytest.approx(0.0, abs=1e-9) for st in steps)
    assert playback_summary(engine, run_id)["n_override_episodes"] == 1
    # From base_link the wall is farther than 3.3 m: no override, the votes decide again.
    run2 = playback(engine, home, bag_id, planner="scripted", switching=cfg, from_footprint=False)
    steps2 = [st for st, _ in stored(engine)[1] if st.run_id == run2]
    assert not any(st.override for st in steps2)
    assert [st.active for st in steps2][4] == "bc"


def test_failed_plan_scores_inf(engine, home: Path, bag_id: int, planners: None) -> None:
    run_id = playback(engine, home, bag_id, planner="scripted", overrides={"empty_bc": "true"})
    steps = [st for st, _ in stored(engine)[1]]
    assert [math.isinf(st.hausdorff) for st in steps][:8] == [False] * 4 + [True] * 4
    assert playback_summary(engine, run_id)["mean_hausdorff"]["bc"] == math.inf


def test_failure_mid_run_writes_nothing(engine, home: Path, bag_id: int, planners: None) -> None:
    playback(engine, home, bag_id, planner="scripted")
    before = stored(engine)
    with pytest.raises(RuntimeError, match="scripted failure at call 6"):
        playback(engine, home, bag_id, planner="scripted", overrides={"fail_at": 6})
    runs, steps = stored(engine)
    assert len(runs) == len(before[0]) == 1
    assert len(steps) == len(before[1])


def test_planner_without_votes_is_refused(engine, home: Path, bag_id: int, planners: None) -> None:
    with pytest.raises(PlaybackError, match="its plan has no 'hybrid' layer \\(has: none\\)"):
        playback(engine, home, bag_id, planner="no_vote")
    with pytest.raises(PlaybackError, match="layers.hybrid.paths lacks 'bc'"):
        playback(engine, home, bag_id, planner="no_vote", overrides={"only_move_base": True})
    with pytest.raises(PlaybackError, match="layers.hybrid.vote is 'teb', expected"):
        playback(engine, home, bag_id, planner="no_vote", overrides={"vote": "teb"})
    assert stored(engine) == ([], [])


def test_unknown_bag_and_run(engine, home: Path, planners: None) -> None:
    with pytest.raises(PlaybackError, match="no bag with id 999"):
        playback(engine, home, 999, planner="scripted")
    with pytest.raises(PlaybackError, match="no playback run with id 7"):
        playback_summary(engine, 7)


def tiny_hybrid_checkpoint(engine, home: Path, dataset_id: int) -> str:
    """An untrained hybrid checkpoint whose classifier always says p_compliant = 0.5.

    Its BC starts at the straight line to the goal (the residual head is zero), and the
    classifier's last layer is zeroed, so both logits are equal whatever the scene.
    """
    torch.manual_seed(0)
    bev = BEVConfig()
    spec = ModelSpec(in_channels=bev.shape[0], state_dim=bev.state_dim, width=8)
    bc, clf = make_net("bc", spec), make_net("classifier", spec)
    torch.nn.init.zeros_(clf.head[-1].weight)
    torch.nn.init.zeros_(clf.head[-1].bias)
    name = "tiny-hybrid"
    payload = {
        "format": CHECKPOINT_FORMAT,
        "kind": "hybrid",
        "nets": {
            "bc": {**net_payload("bc", bc), "bev": bev.to_dict()},
            "classifier": {**net_payload("classifier", clf), "bev": bev.to_dict()},
        },
        "meta": {"name": name},
        "finished": True,
    }
    save_file(payload, home / "checkpoints" / f"{name}.pt")
    register(
        engine,
        name=name,
        kind="hybrid",
        dataset_id=dataset_id,
        split_id=None,
        path_rel=f"checkpoints/{name}.pt",
        config={},
        metrics={},
        code_version="test",
        content_hash=content_hash(payload),
    )
    return name


def test_playback_with_the_hybrid_planner(
    engine, home: Path, bag_id: int, monkeypatch: pytest.MonkeyPatch
) -> None:
    monkeypatch.setattr(registry, "planner_class", {"hybrid": HybridPlanner}.__getitem__)
    with Session(engine) as s:
        bag = s.get(Bag, bag_id)
        first = s.exec(
            select(ScenarioRow).where(ScenarioRow.bag_id == bag_id, ScenarioRow.k == 0)
        ).one()
        s.expunge_all()
    name = tiny_hybrid_checkpoint(engine, home, bag.dataset_id)
    # p_compliant = 0.5 < threshold 0.6: every raw vote is bc; the switch needs 3 of 5.
    run_id = playback(engine, home, bag_id, overrides={"checkpoint": name, "threshold": 0.6})
    steps = [st for st, _ in stored(engine)[1]]
    assert all(st.vote == "bc" and st.p_compliant == 0.5 for st in steps)
    assert [st.active for st in steps] == ["move_base"] * 2 + ["bc"] * (len(steps) - 2)
    # The executed path is the one scored: move_base's at step 0, then BC's: the straight line
    # to the goal in 16 waypoints, within half their 0.625 m spacing of the straight demo.
    arrays = BagArrays(home / bag.arrays_dir)
    sc = build_scenario(arrays, first.odom_index, first.goal_index, history_s=bag.history_s)
    hybrid = HybridPlanner(HybridPlanner.Config(checkpoint=name, threshold=0.6))
    gate = hybrid.plan(sc).layers.hybrid
    assert gate is not None
    assert steps[0].hausdorff == pytest.approx(hausdorff(gate.paths["move_base"], sc.demo_robot))
    assert all(st.hausdorff < 0.4 for st in steps[2:])
    cfg = stored(engine)[0][0].config
    assert cfg["planner_config"]["checkpoint"] == name
    assert cfg["planner_config"]["threshold"] == 0.6
    assert playback_summary(engine, run_id)["n_switches"] == 1
