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


def _pixels(path: Path) -> np.ndarray:
    from PIL import Image

    with Image.open(path) as im:
        return np.asarray(im.convert("RGB"))


def _two_views() -> list[tuple[object, dict[str, PlanResult], dict[str, float]]]:
    from server.planners.registry import make_planner

    views = []
    for goal, person in (((10.0, 0.0), (4.0, 1.0, 0.0, 0.8)), ((6.0, 4.0), (2.0, 2.0, 0.5, 0.0))):
        sc = make_scenario(goal, people=[person], boxes=[(5.0, -2.0, 6.0, -1.0)])
        plan = make_planner("move_base").plan(sc)  # with costmap and people layers
        views.append((sc, {"move_base": plan}, {"move_base": 0.7}))
    return views


def test_a_reused_figure_draws_what_a_fresh_one_does(tmp_path: Path) -> None:
    from server.eval import bev

    (a, plans_a, scores_a), (b, plans_b, scores_b) = _two_views()
    bev._idle.clear()  # a fresh figure for the first render
    first = _pixels(render_bev(a, plans_a, tmp_path / "a1.png", scores=scores_a))
    other = _pixels(render_bev(b, plans_b, tmp_path / "b.png", scores=scores_b))
    kept = len(bev._idle[-1][1].get_children())
    again = _pixels(render_bev(a, plans_a, tmp_path / "a2.png", scores=scores_a))
    assert first.shape == (660, 660, 3)
    assert (first != other).any()
    assert np.array_equal(first, again)  # nothing of b's render is left on the figure
    assert len(bev._idle[-1][1].get_children()) == kept  # each render takes its artists away


def test_renders_on_several_threads_at_once_match_renders_alone(tmp_path: Path) -> None:
    from concurrent.futures import ThreadPoolExecutor

    views = _two_views()
    alone = [
        _pixels(render_bev(sc, plans, tmp_path / f"alone{i}.png", scores=scores))
        for i, (sc, plans, scores) in enumerate(views)
    ]

    def draw(k: int) -> np.ndarray:
        sc, plans, scores = views[k % 2]
        return _pixels(render_bev(sc, plans, tmp_path / f"thread{k}.png", scores=scores))

    with ThreadPoolExecutor(4) as pool:
        drawn = list(pool.map(draw, range(12)))
    for k, pixels in enumerate(drawn):
        assert np.array_equal(pixels, alone[k % 2]), f"render {k} differs"


def test_the_renderer_never_imports_pyplot(tmp_path: Path) -> None:
    """pyplot's global figure state is what needed a lock; the renderer does without it."""
    import subprocess
    import sys

    code = (
        "import sys; from pathlib import Path; from server.eval.bev import render_bev; "
        "from server.planners.base import PlanResult; import numpy as np; "
        "from tests.utils.scenarios import make_scenario; "
        "sc = make_scenario((10.0, 0.0)); "
        "p = PlanResult(np.array([[0.0, 0.0], [10.0, 0.0]]), 0.0); "
        f"render_bev(sc, {{'s': p}}, Path({str(tmp_path / 'x.png')!r})); "
        "assert 'matplotlib.pyplot' not in sys.modules, 'pyplot imported'"
    )
    root = Path(__file__).resolve().parents[2]
    done = subprocess.run([sys.executable, "-c", code], cwd=root, capture_output=True, text=True)
    assert done.returncode == 0, done.stderr
    assert (tmp_path / "x.png").read_bytes()[:8] == PNG
