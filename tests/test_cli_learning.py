"""The learning commands end to end: train, checkpoints, evaluate bc/hybrid, playback, report."""

from __future__ import annotations

import json
from pathlib import Path

from sqlmodel import Session, select
from typer.testing import CliRunner

from server.cli import app
from server.db.models import Bag, Dataset, PlaybackStep
from server.db.models import Scenario as ScenarioRow
from tests.learn.fixtures import engine, learn_root  # noqa: F401 (pytest fixtures)

runner = CliRunner()
TINY_SET = [
    "--set",
    "epochs=2",
    "--set",
    "width=8",
    "--set",
    "batch_size=32",
    "--set",
    "bev.resolution_m=0.2",
    "--set",
    "num_threads=1",
]


def run(*args: str):  # noqa: ANN201
    return runner.invoke(app, list(args), catch_exceptions=False)


def test_train_evaluate_playback_report(engine, tmp_path: Path) -> None:
    names = {}
    for kind in ("classifier", "bc", "hybrid"):
        res = run("train", kind, "--dataset", "campus", "--ood", "lab", "--json", *TINY_SET)
        assert res.exit_code == 0, res.output
        rec = json.loads(res.stdout)
        assert rec["kind"] == kind
        names[kind] = rec["name"]
    assert (
        "ood"
        in json.loads(
            run(
                "train", "classifier", "--dataset", "campus", "--ood", "lab", "--json", *TINY_SET
            ).stdout
        )["metrics"]
    )
    listed = json.loads(run("checkpoints", "--json").stdout)
    assert {c["name"] for c in listed} == set(names.values())
    for ds in ("campus", "lab"):
        res = run(
            "evaluate",
            "--dataset",
            ds,
            "--planners",
            "bc,hybrid",
            "--set",
            f"bc.checkpoint={names['bc']}",
            "--set",
            f"hybrid.checkpoint={names['hybrid']}",
            "--json",
        )
        assert res.exit_code == 0, res.output
        assert all(r["scored"] > 0 for r in json.loads(res.stdout)["runs"])
    out = tmp_path / "rep"
    res = run("report", "--dataset", "campus", "--out", str(out), "--learning", "--ood", "lab")
    assert res.exit_code == 0, res.output
    assert (out / "learning_cdf.png").stat().st_size > 0
    md = (out / "learning_summary.md").read_text()
    for p in ("move_base", "bc", "hybrid"):
        assert f"| {p} |" in md
    assert "out-of-distribution (lab)" in md and "SYNTHETIC" in md
    with Session(engine) as s:
        bag_id = s.exec(select(Bag.id).join(Dataset).where(Dataset.name == "campus")).first()
    res = run("playback", "--bag", str(bag_id), "--set", f"checkpoint={names['hybrid']}", "--json")
    assert res.exit_code == 0, res.output
    summary = json.loads(res.stdout)
    with Session(engine) as s:
        steps = s.exec(select(PlaybackStep).where(PlaybackStep.run_id == summary["run_id"])).all()
    assert len(steps) == summary["n_steps"] > 0
    assert {st.active for st in steps} <= {"move_base", "bc"}


def test_train_explains_missing_labels(engine) -> None:
    with Session(engine) as s:  # a dataset without move_base scores
        s.add(Dataset(name="empty"))
        s.commit()
    res = run("train", "classifier", "--dataset", "empty", *TINY_SET)
    assert res.exit_code == 2
    res = run("train", "magic", "--dataset", "campus")
    assert res.exit_code == 2 and "KIND must be one of" in res.stderr
    res = run("train", "bc", "--dataset", "campus", "--set", "epochz=3")
    assert res.exit_code == 2 and "epochz" in res.stderr


def _first_scenario(engine, dataset: str) -> int:  # noqa: ANN001
    with Session(engine) as s:
        sid = s.exec(
            select(ScenarioRow.id).join(Bag).join(Dataset).where(Dataset.name == dataset)
        ).first()
    assert sid is not None
    return int(sid)


def test_plan_without_a_checkpoint_uses_the_newest(engine) -> None:
    from server.usecases.planning import bev_png

    campus, lab = _first_scenario(engine, "campus"), _first_scenario(engine, "lab")
    res = run("plan", "--scenario", str(campus), "--planner", "bc")
    assert res.exit_code == 2
    assert "no bc checkpoint; train one with `sidewalk train bc --dataset NAME`" in res.stderr
    assert "Traceback" not in res.output
    names = {}
    for kind in ("bc", "hybrid"):
        res = run("train", kind, "--dataset", "campus", "--json", *TINY_SET)
        assert res.exit_code == 0, res.output
        names[kind] = json.loads(res.stdout)["name"]
    for planner, name in names.items():
        res = run("plan", "--scenario", str(campus), "--planner", planner, "--json")
        assert res.exit_code == 0, res.output
        used = json.loads(res.stdout)["checkpoint"]
        assert (used["name"], used["selected"]) == (name, "newest of dataset")
        assert f"{planner}: using {planner} checkpoint '{name}'" in res.stderr
        # lab has no checkpoint of its own: the newest of any dataset, and the message says so
        res = run("plan", "--scenario", str(lab), "--planner", planner, "--json")
        assert res.exit_code == 0, res.output
        used = json.loads(res.stdout)["checkpoint"]
        assert (used["name"], used["selected"], used["dataset"]) == (name, "newest", "campus")
        assert "trained on 'campus'" in res.stderr
    res = run(
        "plan", "--scenario", str(lab), "--planner", "bc", "--set", f"checkpoint={names['bc']}"
    )
    assert res.exit_code == 0 and "using" not in res.stderr  # named: nothing to announce
    res = run("plan", "--scenario", str(campus), "--planner", "straight_line", "--json")
    assert json.loads(res.stdout)["checkpoint"] is None
    assert bev_png(engine, campus, ["bc", "hybrid"], []).startswith(b"\x89PNG")
