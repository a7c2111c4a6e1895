"""The CLI's machine interface: JSON contracts, exit codes, --help everywhere."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
from typer.testing import CliRunner

from server.cli import app
from tests.data.test_ingest import lidar_bag

runner = CliRunner()


def run(*args: str):  # noqa: ANN201
    return runner.invoke(app, list(args), catch_exceptions=False)


@pytest.fixture
def ingested(home: Path, tmp_path: Path) -> Path:
    (tmp_path / "bags").mkdir()
    bag = lidar_bag(tmp_path / "bags" / "A_Jackal_Test_Test_Mon_Dec_14_1.bag")
    res = run("ingest", str(bag), "--dataset", "d")
    assert res.exit_code == 0, res.output
    return bag


def test_scenarios_json_contract(ingested: Path) -> None:
    res = run("scenarios", "--dataset", "d", "--json")
    assert res.exit_code == 0
    items = json.loads(res.stdout)
    assert len(items) > 5
    required = {"id", "bag", "t", "pose_odom", "goal_odom", "goal_robot", "demo_robot", "has_lidar"}
    for it in items:
        assert required <= set(it)
        assert it["bag"] == ingested.name
        assert (
            len(it["pose_odom"]) == 3 and len(it["goal_odom"]) == 2 and len(it["goal_robot"]) == 2
        )
        assert it["demo_robot"][0] == [0.0, 0.0]
        assert it["has_lidar"] is True
        d = np.linalg.norm(np.array(it["goal_odom"]) - np.array(it["pose_odom"][:2]))
        assert d >= 10.0
        np.testing.assert_allclose(it["demo_robot"][-1], it["goal_robot"], atol=1e-3)
    assert items[0]["t"] == pytest.approx(2.0)


def test_score_json(ingested: Path, tmp_path: Path) -> None:
    sc = json.loads(run("scenarios", "--dataset", "d", "--json", "--limit", "1").stdout)[0]
    path = tmp_path / "p.json"
    path.write_text(json.dumps([[0, 0], [sc["goal_robot"][0], 2.0]]))
    res = run("score", "--scenario", str(sc["id"]), "--path", str(path))
    assert res.exit_code == 0, res.output
    out = json.loads(res.stdout)
    assert out["scenario"] == sc["id"]
    demo = np.array(sc["demo_robot"])
    from scipy.spatial.distance import directed_hausdorff

    pts = np.array([[0, 0], [sc["goal_robot"][0], 2.0]])
    ref = max(directed_hausdorff(pts, demo)[0], directed_hausdorff(demo, pts)[0])
    assert out["hausdorff"] == pytest.approx(ref, abs=1e-4)
    assert out["compliant"] is (ref <= 1.0)


def test_score_rejects_bad_path_file(ingested: Path, tmp_path: Path) -> None:
    bad = tmp_path / "bad.json"
    bad.write_text('{"x": 1}')
    res = run("score", "--scenario", "1", "--path", str(bad))
    assert res.exit_code == 2
    assert "bad.json" in res.stderr and "[[x, y], ...]" in res.stderr
    res = run("score", "--scenario", "99999", "--path", str(bad))
    assert res.exit_code == 2


def test_evaluate_json_and_resume(ingested: Path) -> None:
    res = run("evaluate", "--dataset", "d", "--planners", "straight_line", "--json")
    assert res.exit_code == 0, res.output
    out = json.loads(res.stdout)
    run0 = out["runs"][0]
    assert run0["planner"] == "straight_line" and run0["scored"] > 0 and run0["already_scored"] == 0
    total = out["summary"][0]["total"]
    assert total["n"] == run0["scored"]
    # A straight drive: the straight line is the demonstration.
    assert total["pct_compliant"] == 100.0 and total["pct_deviation"] == 0.0
    again = json.loads(run("evaluate", "--dataset", "d", "--json").stdout)
    assert again["runs"][0]["scored"] == 0 and again["runs"][0]["already_scored"] == run0["scored"]


def test_evaluate_table(ingested: Path) -> None:
    res = run("evaluate", "--dataset", "d")
    assert res.exit_code == 0
    assert "% ≤ 1 m" in res.stdout and "% > 3 m" in res.stdout and "all" in res.stdout


def test_evaluate_unknown_dataset_and_planner(home: Path) -> None:
    res = run("evaluate", "--dataset", "nope")
    assert res.exit_code == 2 and "no dataset named 'nope'" in res.stderr
    res = run("evaluate", "--dataset", "nope", "--planners", "magic")
    assert res.exit_code == 2


def test_ingest_exit_code_when_a_bag_fails(home: Path, tmp_path: Path) -> None:
    good = lidar_bag(tmp_path / "A_Jackal_Test_Test_Mon_Dec_14_1.bag")
    bad = tmp_path / "broken.bag"
    bad.write_bytes(b"#ROSBAG V2.0\n" + b"\0" * 50)
    res = run("ingest", str(good), str(bad), "--dataset", "d", "--json")
    assert res.exit_code == 1
    lines = [json.loads(x) for x in res.stdout.splitlines()]
    assert {x["status"] for x in lines} == {"ingested", "failed"}
    assert "broken.bag" in res.stderr


def test_planners_json(home: Path) -> None:
    res = run("planners", "--json")
    data = json.loads(res.stdout)
    assert data["straight_line"]["parameters"][0]["name"] == "spacing_m"


@pytest.mark.parametrize(
    "cmd", ["generate", "ingest", "scenarios", "score", "evaluate", "planners", "demo", "db"]
)
def test_help_everywhere(cmd: str) -> None:
    res = run(cmd, "--help")
    assert res.exit_code == 0
    assert "Usage" in res.stdout


def test_plan_json_and_png(ingested: Path, tmp_path: Path) -> None:
    sc = json.loads(run("scenarios", "--dataset", "d", "--json", "--limit", "1").stdout)[0]
    png = tmp_path / "view.png"
    res = run(
        "plan",
        "--scenario",
        str(sc["id"]),
        "--planner",
        "straight_line",
        "--set",
        "spacing_m=0.5",
        "--json",
        "--png",
        str(png),
    )
    assert res.exit_code == 0, res.output
    out = json.loads(res.stdout)
    path = np.array(out["path_robot"])
    assert path.shape[1] == 2 and np.linalg.norm(np.diff(path, axis=0), axis=1).max() <= 0.5 + 1e-6
    np.testing.assert_allclose(path[-1], sc["goal_robot"], atol=1e-3)
    # Point-set distance: 0.5 m spacing leaves demonstration points up to 0.25 m from the path.
    assert 0.2 < out["hausdorff"] <= 0.25 + 1e-6
    assert out["compliant"] is True and out["failed"] is False
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_plan_rejects_unknown_parameter(ingested: Path) -> None:
    res = run("plan", "--scenario", "1", "--set", "speed=3")
    assert res.exit_code == 2 and "speed" in res.stderr


def test_report_files(ingested: Path, tmp_path: Path) -> None:
    run("evaluate", "--dataset", "d")
    run("evaluate", "--dataset", "d", "--set", "spacing_m=1.0")
    out_dir = tmp_path / "rep"
    res = run("report", "--dataset", "d", "--out", str(out_dir))
    assert res.exit_code == 0, res.output
    for name in ("cdf.png", "cdf.svg", "summary.csv", "summary.md", "scores.csv", "scores.parquet"):
        assert (out_dir / name).stat().st_size > 0
    import pyarrow.parquet as pq

    table = pq.read_table(out_dir / "scores.parquet")
    n = len(json.loads(run("scenarios", "--dataset", "d", "--json").stdout))
    assert table.num_rows == 2 * n  # two configs of one planner
    assert set(table.column("planner").to_pylist()) == {"straight_line#1", "straight_line#2"}
    assert json.loads(table.schema.metadata[b"sidewalk"])["synthetic"] is False
    summary = (out_dir / "summary.csv").read_text().splitlines()
    assert summary[0].startswith("planner,group,label,scenarios,pct_le_1m,pct_gt_3m")


def test_report_without_scores(ingested: Path, tmp_path: Path) -> None:
    res = run("report", "--dataset", "d", "--out", str(tmp_path / "r"))
    assert res.exit_code == 2 and "no scores yet" in res.stderr
