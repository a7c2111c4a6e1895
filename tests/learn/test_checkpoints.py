"""Checkpoint identity (content hash), default checkpoints and results keyed on content."""

from __future__ import annotations

import dataclasses
from pathlib import Path
from typing import Any

import pytest
import torch
from sqlmodel import Session, select

from server.data.queries import load_scenario
from server.db.models import Bag, Checkpoint, Dataset, PlannerConfig, Score
from server.db.models import Scenario as ScenarioRow
from server.eval.evaluate import PlannerSpec, evaluate
from server.learn.bc_planner import BCConfig, BCPlanner
from server.learn.checkpoints import (
    CHECKPOINT_FORMAT,
    CheckpointError,
    bind_to_dataset,
    bind_to_scenario,
    checkpoint_path,
    content_hash,
    net_payload,
    read_file,
    register,
    resolve_checkpoint,
    save_file,
)
from server.learn.hybrid_planner import HybridConfig, HybridPlanner
from server.learn.models import BCNet, ClassifierNet, ModelSpec
from server.learn.train import train_model
from server.planners.base import config_hash
from tests.learn import TINY, TINY_BEV
from tests.learn.fixtures import engine, learn_root, one_thread  # noqa: F401 (pytest fixtures)


def _payload(kind: str, seed: int) -> dict[str, Any]:
    torch.manual_seed(seed)
    spec = ModelSpec(in_channels=TINY_BEV.shape[0], state_dim=TINY_BEV.state_dim, width=8)
    bev = TINY_BEV.to_dict()
    nets = {"bc": {**net_payload("bc", BCNet(spec)), "bev": bev}}
    if kind == "hybrid":
        nets["classifier"] = {**net_payload("classifier", ClassifierNet(spec)), "bev": bev}
    meta = {"config": {"seed": seed, "device": "cpu"}, "history": [{"epoch_s": 0.1}]}
    return {"format": CHECKPOINT_FORMAT, "kind": kind, "nets": nets, "meta": meta}


def hand_made(engine, home: Path, name: str, kind: str, dataset: str, seed: int) -> str:  # noqa: ANN001
    """Register an untrained ``kind`` checkpoint ``name`` of ``dataset``; its content hash."""
    payload = _payload(kind, seed)
    payload["meta"].update(name=name, dataset=dataset)
    path = checkpoint_path(home, name)
    save_file({**payload, "finished": True}, path)
    with Session(engine) as s:
        ds_id = int(s.exec(select(Dataset.id).where(Dataset.name == dataset)).one() or 0)
    h = content_hash(payload)
    register(
        engine,
        name=name,
        kind=kind,
        dataset_id=ds_id,
        split_id=None,
        path_rel=str(path.relative_to(home)),
        config=payload["meta"]["config"],
        metrics={},
        code_version="test",
        content_hash=h,
    )
    return h


def test_content_hash_covers_weights_and_config_only() -> None:
    a = _payload("hybrid", 0)
    assert content_hash(a) == content_hash(_payload("hybrid", 0))
    timings = {**a, "meta": {**a["meta"], "history": [{"epoch_s": 9.9}], "cache": "x"}}
    assert content_hash(timings) == content_hash(a)  # metadata of the run is not identity
    on_gpu = {**a, "meta": {**a["meta"], "config": {"seed": 0, "device": "cuda"}}}
    assert content_hash(on_gpu) == content_hash(a)  # nor the device it ran on
    other_cfg = {**a, "meta": {**a["meta"], "config": {"seed": 1, "device": "cpu"}}}
    assert content_hash(other_cfg) != content_hash(a)
    nudged = _payload("hybrid", 0)
    w = nudged["nets"]["classifier"]["state_dict"]["head.0.weight"]
    w.view(-1)[0] = torch.nextafter(w.view(-1)[0], torch.tensor(1.0))  # one ulp
    assert content_hash(nudged) != content_hash(a)
    assert content_hash(_payload("bc", 0)) != content_hash(a)


def test_resolution_newest_of_the_dataset_then_newest(engine, home: Path) -> None:
    expected = "no bc checkpoint; train one with `sidewalk train bc --dataset NAME`"
    with pytest.raises(CheckpointError) as exc:
        resolve_checkpoint(engine, "bc", "campus")
    assert str(exc.value) == expected
    with pytest.raises(CheckpointError, match="no bc checkpoint"):
        BCPlanner(BCConfig())
    hand_made(engine, home, "c1", "bc", "campus", 1)
    lab_hash = hand_made(engine, home, "l1", "bc", "lab", 2)
    hand_made(engine, home, "c2", "bc", "campus", 3)
    with Session(engine) as s:
        s.add(Dataset(name="empty"))
        s.commit()
    got = resolve_checkpoint(engine, "bc", "campus")
    assert (got.name, got.selected, got.dataset) == ("c2", "newest of dataset", "campus")
    assert resolve_checkpoint(engine, "bc", "lab").name == "l1"
    with Session(engine) as s:  # by dataset id, through a session
        lab_id = s.exec(select(Dataset.id).where(Dataset.name == "lab")).one()
        assert resolve_checkpoint(s, "bc", lab_id).name == "l1"
    fallback = resolve_checkpoint(engine, "bc", "empty")
    assert (fallback.name, fallback.selected) == ("c2", "newest")
    assert "none of dataset 'empty'" in fallback.describe("empty")
    with pytest.raises(CheckpointError, match="no hybrid checkpoint; train one with `sidewalk"):
        resolve_checkpoint(engine, "hybrid", "campus")
    # Retraining c1 (new content under its name) makes it the newest.
    new_c1 = hand_made(engine, home, "c1", "bc", "campus", 4)
    got = resolve_checkpoint(engine, "bc", "campus")
    assert (got.name, got.content_hash) == ("c1", new_c1)
    # A planner without a checkpoint takes the newest; bound to a dataset, that dataset's.
    planner = BCPlanner(BCConfig())
    assert planner.checkpoint_info.name == "c1" and planner.checkpoint_info.auto
    assert planner.config.checkpoint == "c1" and planner.config.checkpoint_sha256 == new_c1
    on_lab = bind_to_dataset(planner, engine, "lab")
    assert on_lab.config.checkpoint == "l1" and on_lab.config.checkpoint_sha256 == lab_hash
    assert on_lab.checkpoint_info.selected == "newest of dataset"
    sc = load_scenario(engine, _lab_scenario(engine))
    assert bind_to_scenario(BCPlanner(BCConfig()), engine, sc).config.checkpoint == "l1"
    # A named checkpoint is never rebound.
    named = BCPlanner(BCConfig(checkpoint="c2"))
    assert bind_to_dataset(named, engine, "lab") is named and not named.checkpoint_info.auto


def _lab_scenario(engine) -> int:  # noqa: ANN001
    with Session(engine) as s:
        sid = s.exec(
            select(ScenarioRow.id).join(Bag).join(Dataset).where(Dataset.name == "lab")
        ).first()
    assert sid is not None
    return int(sid)


def test_planner_config_hash_is_the_content_not_the_device(engine, home: Path) -> None:
    first = hand_made(engine, home, "h", "hybrid", "campus", 1)
    by_name = HybridPlanner(HybridConfig(checkpoint="h"))
    with Session(engine) as s:
        ckpt_id = s.exec(select(Checkpoint.id).where(Checkpoint.name == "h")).one()
    by_id = HybridPlanner(HybridConfig(checkpoint=str(ckpt_id)))
    assert by_id.config == by_name.config  # pinned to the name and the content hash
    assert by_name.config.checkpoint_sha256 == first
    cpu = config_hash("hybrid", by_name.config)
    cuda = dataclasses.replace(by_name.config, device="cuda:0")  # a config only: nothing loads
    assert config_hash("hybrid", cuda) == cpu
    second = hand_made(engine, home, "h", "hybrid", "campus", 2)  # retrained under its name
    again = HybridPlanner(HybridConfig(checkpoint="h"))
    assert again.config.checkpoint_sha256 == second != first
    assert config_hash("hybrid", again.config) != cpu
    # A config pinned to the old content (e.g. given to an evaluate worker) is refused.
    with pytest.raises(CheckpointError, match="checkpoint 'h' has changed"):
        HybridPlanner(by_name.config)


def _scores(engine, pc_id: int) -> dict[int, float]:  # noqa: ANN001
    with Session(engine) as s:
        rows = s.exec(
            select(Score.scenario_id, Score.hausdorff).where(Score.planner_config_id == pc_id)
        ).all()
    return {int(a): float(b) for a, b in rows}


def test_retraining_under_a_name_gives_new_scores(engine, home: Path) -> None:
    spec = PlannerSpec("bc", (("checkpoint", "same"),))
    first = train_model("bc", engine=engine, home=home, dataset="campus", name="same", config=TINY)
    [run1] = evaluate("lab", [spec], engine=engine, home=home)
    assert run1.n_scored > 0 and run1.n_already == 0
    again = dataclasses.replace(TINY, seed=1)
    second = train_model(
        "bc", engine=engine, home=home, dataset="campus", name="same", config=again, resume=False
    )
    assert second.id == first.id and second.content_hash != first.content_hash
    assert read_file(home / second.path)["meta"]["content_hash"] == second.content_hash
    [run2] = evaluate("lab", [spec], engine=engine, home=home)
    assert run2.planner_config_id != run1.planner_config_id
    assert run2.n_scored == run1.n_scored and run2.n_already == 0  # nothing reused
    old, new = _scores(engine, run1.planner_config_id), _scores(engine, run2.planner_config_id)
    assert old.keys() == new.keys() and old != new
    with Session(engine) as s:
        stored = s.get(PlannerConfig, run2.planner_config_id)
        assert stored is not None
        assert stored.config["checkpoint_sha256"] == second.content_hash
    # Without a checkpoint parameter evaluate uses the dataset's newest: the retrained one.
    [auto] = evaluate("campus", [PlannerSpec("bc")], engine=engine, home=home)
    assert auto.checkpoint is not None and auto.checkpoint["selected"] == "newest of dataset"
    assert run2.checkpoint is not None and run2.checkpoint["selected"] == "parameter"
    with Session(engine) as s:
        stored = s.get(PlannerConfig, auto.planner_config_id)
        assert stored is not None and stored.config["checkpoint"] == "same"
        assert stored.config["checkpoint_sha256"] == second.content_hash
