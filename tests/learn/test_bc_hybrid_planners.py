"""The bc and hybrid planners: checkpoints found through the settings, switching by p_compliant."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest
import torch
from sqlmodel import Session, select

from server.data.queries import load_scenario
from server.db.models import Dataset
from server.db.models import Scenario as ScenarioRow
from server.learn.bc_planner import BCConfig, BCPlanner
from server.learn.checkpoints import (
    CHECKPOINT_FORMAT,
    CheckpointError,
    checkpoint_path,
    content_hash,
    net_payload,
    register,
    save_file,
)
from server.learn.hybrid_planner import HybridConfig, HybridPlanner
from server.learn.models import BCNet, ClassifierNet, ModelSpec
from server.learn.train import train_model
from server.planners.move_base import MoveBasePlanner
from tests.learn import TINY, TINY_BEV
from tests.learn.fixtures import engine, learn_root, one_thread  # noqa: F401 (pytest fixtures)


def fixed_hybrid(engine, home: Path, name: str, logit_compliant: float) -> None:
    """A hybrid checkpoint whose classifier outputs logits (0, logit_compliant) everywhere and
    whose BC is the untrained straight line to the goal."""
    spec = ModelSpec(in_channels=TINY_BEV.shape[0], state_dim=TINY_BEV.state_dim, width=8)
    bc, clf = BCNet(spec), ClassifierNet(spec)
    with torch.no_grad():
        clf.head[-1].weight.zero_()
        clf.head[-1].bias.copy_(torch.tensor([0.0, logit_compliant]))
    bev = TINY_BEV.to_dict()
    path = checkpoint_path(home, name)
    meta = {"name": name, "dataset": "campus"}
    nets = {
        "bc": {**net_payload("bc", bc), "bev": bev},
        "classifier": {**net_payload("classifier", clf), "bev": bev},
    }
    payload = {"format": CHECKPOINT_FORMAT, "kind": "hybrid", "nets": nets, "meta": meta}
    save_file({**payload, "finished": True}, path)
    with Session(engine) as s:
        ds_id = s.exec(select(Dataset.id).where(Dataset.name == "campus")).one()
    register(
        engine,
        name=name,
        kind="hybrid",
        dataset_id=ds_id,
        split_id=None,
        path_rel=str(path.relative_to(home)),
        config={},
        metrics={},
        code_version="test",
        content_hash=content_hash(payload),
    )


def some_scenario(engine, k: int = 5):  # noqa: ANN201
    with Session(engine) as s:
        sid = s.exec(
            select(ScenarioRow.id).where(ScenarioRow.bag_id == 4, ScenarioRow.k == k)
        ).one()
    return load_scenario(engine, sid)


@pytest.mark.parametrize(
    ("logit", "threshold", "vote"),
    [
        (2.0, 0.5, "move_base"),  # p = 0.881 >= 0.5
        (2.0, 0.9, "bc"),  # p = 0.881 < 0.9
        (-1.0, 0.2, "move_base"),  # p = 0.269 >= 0.2
        (-1.0, 0.5, "bc"),
        (0.0, 0.5, "move_base"),  # p = 0.5 exactly: at the threshold move_base is trusted
    ],
)
def test_hybrid_picks_by_p_compliant(
    engine, home: Path, logit: float, threshold: float, vote: str
) -> None:
    fixed_hybrid(engine, home, "fixed", logit)
    sc = some_scenario(engine)
    out = HybridPlanner(HybridConfig(checkpoint="fixed", threshold=threshold, spacing_m=0.0)).plan(
        sc
    )
    gate = out.layers.hybrid
    assert gate is not None
    assert gate.p_compliant == pytest.approx(1.0 / (1.0 + math.exp(-logit)), abs=1e-9)
    assert gate.vote == vote
    mb_result = MoveBasePlanner().plan(sc)
    mb = mb_result.path_robot
    np.testing.assert_array_equal(gate.paths["move_base"], mb)
    bc = gate.paths["bc"]
    assert bc.shape == (17, 2) and np.array_equal(bc[0], [0.0, 0.0])
    np.testing.assert_allclose(bc[-1], sc.goal_robot, atol=1e-5)  # straight-line BC
    np.testing.assert_array_equal(out.path_robot, mb if vote == "move_base" else bc)
    # The status is the chosen candidate's (BC always answers with a path).
    assert out.status == (mb_result.status if vote == "move_base" else "ok")
    assert out.layers.costmap is not None and out.duration_s > 0
    assert out.layers.checkpoint == "fixed"


def test_planners_refuse_missing_or_wrong_checkpoints(engine, home: Path) -> None:
    with pytest.raises(CheckpointError, match="no bc checkpoint; train one with `sidewalk train"):
        BCPlanner(BCConfig())
    with pytest.raises(CheckpointError, match="no checkpoint named 'ghost'.*none"):
        HybridPlanner(HybridConfig(checkpoint="ghost"))
    fixed_hybrid(engine, home, "fixed", 0.0)
    row = train_model("bc", engine=engine, home=home, dataset="campus", config=TINY)
    with pytest.raises(CheckpointError, match="is a bc checkpoint; this planner needs hybrid"):
        HybridPlanner(HybridConfig(checkpoint=row.name))
    with pytest.raises(ValueError, match="threshold"):
        HybridConfig(checkpoint="fixed", threshold=1.5)


def test_trained_planners_plan_from_the_scenario_alone(engine, home: Path) -> None:
    bc_row = train_model("bc", engine=engine, home=home, dataset="campus", config=TINY)
    hyb_row = train_model("hybrid", engine=engine, home=home, dataset="campus", config=TINY)
    sc = some_scenario(engine, k=8)
    bc = BCPlanner(BCConfig(checkpoint=bc_row.name, spacing_m=0.0)).plan(sc)
    assert bc.path_robot.shape == (17, 2) and np.array_equal(bc.path_robot[0], [0.0, 0.0])
    assert np.linalg.norm(bc.path_robot[-1] - sc.goal_robot) < 1.5
    # By id, and the same prediction twice (cached networks, no state between calls).
    again = BCPlanner(BCConfig(checkpoint=str(bc_row.id), spacing_m=0.0)).plan(sc)
    np.testing.assert_array_equal(again.path_robot, bc.path_robot)
    hyb = HybridPlanner(HybridConfig(checkpoint=hyb_row.name, spacing_m=0.0))
    out = hyb.plan(sc)
    assert set(out.layers.names()) >= {"hybrid", "costmap", "checkpoint"}
    gate = out.layers.hybrid
    assert gate is not None and gate.p_compliant is not None
    assert 0.0 <= gate.p_compliant <= 1.0
    assert set(gate.paths) == {"move_base", "bc"}
    # A hybrid checkpoint used by the bc planner gives its D^N-trained BC.
    dn = BCPlanner(BCConfig(checkpoint=hyb_row.name, spacing_m=0.0)).plan(sc)
    np.testing.assert_array_equal(dn.path_robot, gate.paths["bc"])
