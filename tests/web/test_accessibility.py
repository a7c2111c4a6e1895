"""axe-core on every page of the dashboard (tests/web/conftest.py's real server): no violation
of impact "serious" or "critical". Each page is signed in as an admin, so every control the
richest role sees (annotation panel, plan now, start/cancel a job) is checked too.

axe-core comes from web/node_modules (a devDependency of web/package.json, installed by
``scripts/web.sh build``), injected into the page and run on the whole document once the
page has drawn its data. The 3-D tab's viser iframe is a third-party page and is not scanned;
the iframe element itself (its title) is.
"""

from __future__ import annotations

import re
import time
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import httpx
import pytest
from playwright.sync_api import Page, expect

from tests.web.conftest import ROOT, Site
from tests.web.pages import TIMEOUT_MS, api

AXE_JS = ROOT / "web" / "node_modules" / "axe-core" / "axe.min.js"
BLOCKING = ("serious", "critical")
DRAWN = "id => performance.getEntriesByName('sw:canvas-drawn').some(e => e.detail.scenario === id)"


@dataclass(frozen=True)
class Ctx:
    site: Site
    scenario_id: int  # move_base's worst scenario
    bag_id: int
    job_id: int  # a finished evaluation job


@dataclass(frozen=True)
class PageCase:
    name: str
    path: Callable[[Ctx], str]  # the route, with its query
    ready: Callable[[Page, Ctx], None]  # waits until the page shows its data
    signed_in: bool = True


def _visible(test_id: str) -> Callable[[Page, Ctx], None]:
    def ready(page: Page, _ctx: Ctx) -> None:
        expect(page.get_by_test_id(test_id).first).to_be_visible(timeout=TIMEOUT_MS)

    return ready


def _scenario_drawn(page: Page, ctx: Ctx) -> None:
    page.wait_for_function(DRAWN, arg=ctx.scenario_id, timeout=TIMEOUT_MS)
    expect(page.get_by_test_id("plan-row").first).to_be_visible()


def _scenario_forms(page: Page, ctx: Ctx) -> None:
    """The review page with its write forms open: plan now and a new annotation."""
    _scenario_drawn(page, ctx)
    page.get_by_test_id("plan-now").locator("summary").click()
    page.get_by_test_id("annotate").click()
    expect(page.get_by_role("form", name="New annotation")).to_be_visible(timeout=TIMEOUT_MS)
    expect(page.get_by_test_id("plan-now").locator("form")).to_be_visible()


def _jobs(page: Page, _ctx: Ctx) -> None:
    """The list and the start form with its planner choices (a query of their own)."""
    expect(page.get_by_test_id("jobs-table")).to_be_visible(timeout=TIMEOUT_MS)
    form = page.get_by_role("form", name="Start an evaluation")
    expect(form.get_by_role("checkbox").first).to_be_visible(timeout=TIMEOUT_MS)


def _view3d(page: Page, _ctx: Ctx) -> None:
    expect(page.get_by_test_id("view3d-frame")).to_be_visible(timeout=90_000)


def _timeline(page: Page, _ctx: Ctx) -> None:
    canvas = page.get_by_test_id("scene-canvas")
    expect(canvas).to_have_attribute(
        "data-drawn-scenario", re.compile(r"^\d+$"), timeout=TIMEOUT_MS
    )
    expect(page.get_by_test_id("strips").locator("svg").first).to_be_visible()


def _help(page: Page, _ctx: Ctx) -> None:
    expect(page.get_by_test_id("planner-table")).to_be_visible(timeout=TIMEOUT_MS)
    page.keyboard.press("?")
    expect(page.get_by_role("dialog", name="Keyboard shortcuts")).to_be_visible()


def _sign_in_form(page: Page, _ctx: Ctx) -> None:
    expect(page.get_by_label("API token")).to_be_visible(timeout=TIMEOUT_MS)


def _not_found(page: Page, _ctx: Ctx) -> None:
    expect(page.get_by_role("heading", name="Not found")).to_be_visible(timeout=TIMEOUT_MS)


PAGES = [
    PageCase("overview", lambda c: f"/?dataset={c.site.dataset}", _visible("planner-table")),
    PageCase("help-overlay", lambda c: f"/?dataset={c.site.dataset}", _help),
    PageCase(
        "scenario-list",
        lambda c: f"/scenarios?dataset={c.site.dataset}&planner=move_base",
        _visible("hausdorff"),
    ),
    PageCase(
        "scenario-list-sample",
        lambda c: f"/scenarios?dataset={c.site.dataset}&planner=move_base&sample=5&seed=7&i=0",
        _visible("tally"),
    ),
    PageCase("scenario-review", lambda c: f"/scenarios/{c.scenario_id}", _scenario_drawn),
    PageCase("scenario-review-forms", lambda c: f"/scenarios/{c.scenario_id}", _scenario_forms),
    PageCase("scenario-review-3d", lambda c: f"/scenarios/{c.scenario_id}?tab=3d", _view3d),
    PageCase("bag-timeline", lambda c: f"/bags/{c.bag_id}?planner=move_base", _timeline),
    PageCase("jobs", lambda c: f"/jobs?dataset={c.site.dataset}", _jobs),
    PageCase("job-detail", lambda c: f"/jobs/{c.job_id}", _visible("job-status")),
    PageCase("sign-in", lambda _c: "/sign-in", _sign_in_form, signed_in=False),
    PageCase("not-found", lambda _c: "/no-such-page", _not_found),
]


@pytest.fixture(scope="module")
def ctx(site: Site) -> Ctx:
    worst = api(site, "/review/queue", dataset=site.dataset, planner="move_base", limit=1)
    bags = api(site, "/bags", dataset=site.dataset)["data"]
    # A configuration every scenario is already scored with: the job has nothing to run and
    # finishes at once, so it neither waits behind nor delays the other tests' jobs.
    r = httpx.post(
        f"{site.url}/api/v1/jobs",
        json={"dataset": site.dataset, "planners": [{"name": "straight_line", "params": {}}]},
        headers={"Authorization": f"Bearer {site.tokens['admin']}"},
        timeout=60,
    )
    assert r.status_code == 202, r.text
    job_id = r.json()["id"]
    deadline = time.monotonic() + 120
    while api(site, f"/jobs/{job_id}")["status"] not in ("done", "failed", "cancelled"):
        assert time.monotonic() < deadline, f"job {job_id} did not finish within 120 s"
        time.sleep(0.5)
    return Ctx(site, worst["data"][0]["id"], bags[0]["id"], job_id)


def sign_in(page: Page, site: Site, role: str) -> None:
    page.goto(f"{site.url}/sign-in")
    page.get_by_label("API token").fill(site.tokens[role])
    page.get_by_role("button", name="Sign in").click()
    expect(page.get_by_test_id("who")).to_contain_text(f"web-{role} ({role})", timeout=TIMEOUT_MS)


def describe(violations: list[dict[str, Any]]) -> str:
    lines = []
    for v in violations:
        lines.append(f"[{v['impact']}] {v['id']}: {v['help']} ({v['helpUrl']})")
        for node in v["nodes"]:
            lines.append(f"    at {' >> '.join(map(str, node['target']))}")
            lines.append(f"       {node['html'][:200]}")
            summary = node.get("failureSummary") or ""
            lines.extend(f"       {s}" for s in summary.splitlines())
    return "\n".join(lines)


def run_axe(page: Page) -> list[dict[str, Any]]:
    page.add_script_tag(path=str(AXE_JS))
    result = page.evaluate("() => axe.run(document, {iframes: false, resultTypes: ['violations']})")
    # resultTypes trims the nodes of passes, not the rules: none passing means axe did not run.
    assert result["passes"], f"axe ran no rule on {page.url}"
    return result["violations"]


@pytest.mark.parametrize("case", PAGES, ids=[p.name for p in PAGES])
def test_axe_finds_no_serious_violation(page: Page, ctx: Ctx, case: PageCase) -> None:
    assert AXE_JS.is_file(), f"{AXE_JS} missing: run `npm ci` in web/ (scripts/web.sh build does)"
    if case.signed_in:
        sign_in(page, ctx.site, "admin")
    page.goto(ctx.site.url + case.path(ctx))
    case.ready(page, ctx)
    violations = run_axe(page)
    blocking = [v for v in violations if v["impact"] in BLOCKING]
    minor = [v for v in violations if v["impact"] not in BLOCKING]
    if minor:
        print(f"{case.name}: minor violations (not failing)\n{describe(minor)}")
    assert not blocking, f"{case.name} ({page.url}):\n{describe(blocking)}"
