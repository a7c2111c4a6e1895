"""Planners are found by name: building one imports that planner only, so the geometric
planners and the baseline run without torch (which only bc and hybrid need)."""

from __future__ import annotations

import json
import subprocess
import sys
from importlib.metadata import EntryPoint
from pathlib import Path

import pytest

import server.planners.registry as registry
from server.planners.registry import (
    PlannerError,
    available_planners,
    planner_class,
    planner_names,
)
from server.planners.straight_line import StraightLinePlanner

ROOT = Path(__file__).resolve().parents[2]
BUILT_IN = {
    "bc",
    "cohan",
    "human_aware",
    "hybrid",
    "move_base",
    "move_base_social",
    "straight_line",
}

# Builds and runs the baseline on a scenario in a fresh interpreter, then reports which of
# the heavy modules got imported on the way.
_PLAN_STRAIGHT_LINE = """
import json, sys
from server.planners.registry import make_planner, planner_names
from tests.utils.scenarios import make_scenario

names = planner_names()
result = make_planner("straight_line").plan(make_scenario((10.0, 0.0), n_scans=2))
print(json.dumps({
    "names": names,
    "status": result.status,
    "points": len(result.path_robot),
    "torch": "torch" in sys.modules,
    "bc": "server.learn.bc_planner" in sys.modules,
}))
"""


def test_building_straight_line_does_not_import_torch() -> None:
    proc = subprocess.run(
        [sys.executable, "-c", _PLAN_STRAIGHT_LINE],
        cwd=ROOT,
        capture_output=True,
        text=True,
        timeout=300,
        check=False,
    )
    assert proc.returncode == 0, proc.stderr
    seen = json.loads(proc.stdout.strip().splitlines()[-1])
    assert BUILT_IN <= set(seen["names"])  # listing the names loads none of them
    assert seen["status"] == "ok" and seen["points"] > 1
    assert not seen["bc"], "building straight_line imported server.learn.bc_planner"
    assert not seen["torch"], "building straight_line imported torch"


def test_names_classes_and_listing_agree() -> None:
    names = planner_names()
    assert names == sorted(names)
    assert BUILT_IN <= set(names)
    assert planner_class("straight_line") is StraightLinePlanner
    listing = available_planners()
    assert list(listing) == names
    assert listing["straight_line"] is StraightLinePlanner


def _fake_entry_points(monkeypatch: pytest.MonkeyPatch, **values: str) -> None:
    eps = [EntryPoint(name, value, registry.GROUP) for name, value in values.items()]
    monkeypatch.setattr(
        registry, "entry_points", lambda group: eps if group == registry.GROUP else []
    )


def test_a_broken_plugin_fails_only_when_used(monkeypatch: pytest.MonkeyPatch) -> None:
    _fake_entry_points(
        monkeypatch,
        straight_line="server.planners.straight_line:StraightLinePlanner",
        broken="no_such_module_for_sidewalk:Planner",
        not_a_class="server.planners.straight_line:straight_line",
    )
    assert planner_class("straight_line") is StraightLinePlanner
    with pytest.raises(
        PlannerError,
        match=r"planner entry point 'broken' \(no_such_module_for_sidewalk:Planner\) failed to "
        r"load: No module named 'no_such_module_for_sidewalk'",
    ):
        planner_class("broken")
    with pytest.raises(PlannerError, match="'not_a_class' .* is not a class"):
        planner_class("not_a_class")
    # The listing loads every planner, so it reports the broken one.
    with pytest.raises(PlannerError, match="'broken'"):
        available_planners()


def test_unknown_planner_names_the_installed_ones(monkeypatch: pytest.MonkeyPatch) -> None:
    with pytest.raises(PlannerError, match=r"unknown planner 'nope' \(available: bc, cohan, "):
        planner_class("nope")
    _fake_entry_points(monkeypatch)
    with pytest.raises(PlannerError, match=r"unknown planner 'nope' \(available: none\)"):
        planner_class("nope")
