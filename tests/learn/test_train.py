"""Training bc / classifier / hybrid on tiny generated data: labels, checkpoints, resume."""

from __future__ import annotations

import dataclasses
from pathlib import Path

import numpy as np
import pytest
import torch
from sqlmodel import Session, col, select

from server.db.models import Checkpoint, Dataset, PlannerConfig, Score
from server.learn.cache import build_cache
from server.learn.checkpoints import CheckpointError, load_checkpoint, read_file
from server.learn.train import (
    TrainError,
    TrainEvent,
    compliance_labels,
    move_base_scores,
    predict,
    train_model,
)
from tests.learn import TINY
from tests.learn.fixtures import engine, learn_root, one_thread  # noqa: F401 (pytest fixtures)


def test_labels_come_from_the_chosen_move_base_scores(engine, home: Path) -> None:
    real, real_id = move_base_scores(engine, "campus")
    assert real and all(h >= 0 for h in real.values())
    some = sorted(real)[:3]
    with Session(engine) as s:  # a newer, hand-made move_base config scoring three scenarios
        pc = PlannerConfig(planner="move_base", config_hash="hand-made", config={})
        s.add(pc)
        s.commit()
        s.refresh(pc)
        for sid, h in zip(some, (0.5, 1.0, 1.5), strict=True):
            s.add(
                Score(
                    scenario_id=sid, planner_config_id=pc.id, hausdorff=h, duration_s=0.0, n_path=2
                )
            )
        s.add(PlannerConfig(planner="straight_line", config_hash="x", config={}))
        s.commit()
        hand_id = pc.id
    newest, chosen = move_base_scores(engine, "campus")
    assert chosen == hand_id and newest == dict(zip(some, (0.5, 1.0, 1.5), strict=True))
    assert move_base_scores(engine, "campus", real_id) == (real, real_id)
    with pytest.raises(TrainError, match="not a move_base config scored on 'campus'"):
        move_base_scores(engine, "campus", 999)
    cache = build_cache(engine, home, "campus", TINY.bev)
    labels, h = compliance_labels(cache, newest, 1.0)
    rows = cache.rows_of_scenarios(np.array(some))
    assert labels[rows].tolist() == [1, 1, 0]  # <= epsilon is compliant, the boundary included
    assert (labels == -1).sum() == len(cache) - 3  # unscored scenarios carry no label
    with Session(engine) as s:
        s.add(Dataset(name="empty"))
        s.commit()
    with pytest.raises(TrainError, match="sidewalk evaluate --dataset empty --planners move_base"):
        move_base_scores(engine, "empty")


def test_bc_trains_registers_and_round_trips(engine, home: Path) -> None:
    events: list[TrainEvent] = []
    row = train_model(
        "bc", engine=engine, home=home, dataset="campus", config=TINY, progress=events.append
    )
    assert row.name.startswith("bc-campus-") and row.kind == "bc"
    assert (home / row.path).is_file() and row.path == f"checkpoints/{row.name}.pt"
    assert {"val", "test"} <= set(row.metrics) and row.metrics["test"]["n"] > 0
    assert row.code_version.startswith("0.1.0+")
    stages = {e.stage for e in events}
    assert {"cache", "batch", "epoch", "done"} <= stages
    assert [e.epoch for e in events if e.stage == "epoch"] == [1, 2, 3]
    loaded = load_checkpoint(engine, home, row.name)
    meta = loaded.meta
    assert meta["split"]["bags"] == {"train": [1, 3], "val": [2], "test": [4]}
    assert meta["config"]["epochs"] == 3 and len(meta["history"]) == 3
    assert all(h["data_s"] <= h["epoch_s"] for h in meta["history"])
    cache = build_cache(engine, home, "campus", TINY.bev)
    rows = cache.rows_of_bags([4])
    a = predict(loaded.model, cache, rows)
    b = predict(load_checkpoint(engine, home, str(row.id)).model, cache, rows)  # by id
    np.testing.assert_array_equal(a, b)
    assert a.shape == (rows.size, 16, 2)
    # Robot frame: the last waypoint sits near the goal (straight-line residual design).
    goal = np.asarray(cache.state[rows, :2])
    assert np.median(np.linalg.norm(a[:, -1] - goal, axis=1)) < 1.0
    # A finished checkpoint is returned as it is, not retrained.
    again = train_model("bc", engine=engine, home=home, dataset="campus", config=TINY)
    assert again.id == row.id
    with pytest.raises(CheckpointError, match=rf"no checkpoint named 'nope'.*{row.name} \(bc\)"):
        load_checkpoint(engine, home, "nope")


class Interrupt(Exception):
    pass


def test_interrupted_training_resumes_to_the_same_weights(engine, home: Path) -> None:
    cfg = dataclasses.replace(TINY, epochs=4, patience=10, loss="soft_hausdorff")
    full = train_model("bc", engine=engine, home=home, dataset="campus", name="full", config=cfg)

    def stop_after_two(e: TrainEvent) -> None:
        if e.stage == "epoch" and e.epoch == 2:
            raise Interrupt

    with pytest.raises(Interrupt):
        train_model(
            "bc",
            engine=engine,
            home=home,
            dataset="campus",
            name="cut",
            config=cfg,
            progress=stop_after_two,
        )
    partial = read_file(home / "checkpoints" / "cut.pt")
    assert not partial["finished"] and partial["train_state"]["epoch"] == 2
    with Session(engine) as s:  # not registered until finished
        assert s.exec(select(Checkpoint).where(Checkpoint.name == "cut")).first() is None
    epochs: list[int] = []
    resumed = train_model(
        "bc",
        engine=engine,
        home=home,
        dataset="campus",
        name="cut",
        config=cfg,
        progress=lambda e: epochs.append(e.epoch) if e.stage == "epoch" else None,
    )
    assert epochs == [3, 4]  # continued, not restarted
    a = load_checkpoint(engine, home, full.name).model.state_dict()
    b = load_checkpoint(engine, home, resumed.name).model.state_dict()
    for k in a:
        torch.testing.assert_close(a[k], b[k], rtol=0, atol=0)
    other = dataclasses.replace(cfg, lr=1e-2)
    with pytest.raises(TrainError, match="exists with another kind or config"):
        train_model("bc", engine=engine, home=home, dataset="campus", name="cut", config=other)
    over = train_model(
        "bc", engine=engine, home=home, dataset="campus", name="cut", config=other, resume=False
    )
    assert over.id == resumed.id and over.config["lr"] == 1e-2


def test_classifier_and_hybrid(engine, home: Path) -> None:
    cfg = dataclasses.replace(TINY, ood_dataset="lab")
    # No classifier yet: the hybrid trains one, then its BC on D^N only.
    hyb = train_model("hybrid", engine=engine, home=home, dataset="campus", config=cfg)
    with Session(engine) as s:
        kinds = sorted(s.exec(select(Checkpoint.kind)).all())
        clf_row = s.exec(select(Checkpoint).where(Checkpoint.kind == "classifier")).one()
    assert kinds == ["classifier", "hybrid"]
    m = clf_row.metrics
    for part in ("val", "test", "ood"):
        assert {"accuracy", "precision", "recall", "roc_auc", "n"} <= set(m[part])
    assert m["ood"]["dataset"] == "lab" and m["ood"]["n"] > 0
    assert m["val"]["roc_auc"] is not None and 0.0 <= m["val"]["roc_auc"] <= 1.0
    loaded = load_checkpoint(engine, home, hyb.name)
    assert set(loaded.models) == {"bc", "classifier"}
    assert loaded.meta["classifier_checkpoint"] == clf_row.name
    # D^N: exactly the train-split scenarios where stored move_base misses by > 1 m.
    scores, _ = move_base_scores(engine, "campus")
    cache = build_cache(engine, home, "campus", cfg.bev)
    labels, _ = compliance_labels(cache, scores, 1.0)
    train_rows = cache.rows_of_bags([1, 3])
    n_dn = int((labels[train_rows] == 0).sum())
    assert n_dn > 0 and loaded.meta["n_non_compliant"]["train"] == n_dn
    assert {"move_base", "bc_dn", "hybrid"} <= set(hyb.metrics["val"])
    # The bundled classifier is a copy of the classifier checkpoint.
    clf = load_checkpoint(engine, home, clf_row.name).model.state_dict()
    for k, v in loaded.models["classifier"].state_dict().items():
        torch.testing.assert_close(v, clf[k], rtol=0, atol=0)
    # Named classifier of another kind is refused.
    bad = dataclasses.replace(cfg, classifier_checkpoint=hyb.name)
    with pytest.raises(CheckpointError, match="is a hybrid checkpoint, not classifier"):
        train_model("hybrid", engine=engine, home=home, dataset="campus", config=bad)
    with Session(engine) as s:
        assert len(s.exec(select(Checkpoint).where(col(Checkpoint.kind) == "hybrid")).all()) == 1
