"""The bird's-eye view: typed layers, and ok / partial / failed plans drawn apart."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from server.eval.bev import REASON_CHARS, plan_label, render_bev
from server.perception.people import Person
from server.planners.base import HybridVote, PlanLayers, PlanResult
from tests.utils.scenarios import make_scenario

PNG = b"\x89PNG\r\n\x1a\n"
PATH = np.array([[0.0, 0.0], [5.0, 0.5], [10.0, 0.0]])


def test_labels_say_the_status_and_the_score() -> None:
    assert plan_label("move_base", PlanResult(PATH, 0.0), 0.412) == "move_base (H=0.41 m)"
    assert plan_label("move_base", PlanResult(PATH, 0.0), None) == "move_base"
    partial = PlanResult(PATH, 0.0, status="partial", reason="budget")
    assert plan_label("human_aware", partial, 2.5) == "human_aware (partial, H=2.50 m)"
    failed = PlanResult.failure("navfn: no route", 0.0)
    assert plan_label("cohan", failed, math.inf) == "cohan: no path (navfn: no route)"
    long = plan_label("cohan", PlanResult.failure("x" * 200, 0.0), math.inf)
    assert long == f"cohan: no path ({'x' * (REASON_CHARS - 3)}...)"
    gate = HybridVote(vote="bc", paths={"bc": PATH, "move_base": np.zeros((0, 2))})
    voted = PlanResult(PATH, 0.0, layers=PlanLayers(hybrid=gate))
    assert plan_label("hybrid", voted, 0.2) == "hybrid [bc] (H=0.20 m)"


@pytest.mark.parametrize("suffix", [".png", ".svg"])
def test_render_with_people_and_every_status(tmp_path: Path, suffix: str) -> None:
    sc = make_scenario((10.0, 0.0), people=[(4.0, 1.0, 0.0, 0.8)])
    people = (Person(4.0, 1.0, 0.0, 0.8, 0.25),)
    plans = {
        "ok": PlanResult(PATH, 0.0, layers=PlanLayers(people=people)),
        "partial": PlanResult(PATH[:2], 0.0, status="partial", reason="budget"),
        "failed": PlanResult.failure("navfn: no route", 0.0),
    }
    scores = {"ok": 0.5, "partial": 5.0, "failed": math.inf}
    out = render_bev(sc, plans, tmp_path / f"bev{suffix}", scores=scores)
    data = out.read_bytes()
    if suffix == ".png":
        assert data[:8] == PNG
    else:
        svg = data.decode()
        # The legend names the failure: nothing is drawn for it but the entry.
        assert "no path (navfn: no route)" in svg and "partial, H=5.00 m" in svg
        assert "SYNTHETIC" in svg
