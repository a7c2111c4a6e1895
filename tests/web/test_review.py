"""The scenario review page, its 3-D tab and the bag timeline in Chromium against a real
server (tests/web/conftest.py): the canvas is drawn (its performance mark), planner toggles
live in the URL and the legend, annotations survive a reload of the deep link, a viewer gets
no write controls and the API refuses them, j/k steps through the list a scenario was opened
from, the 3-D iframe holds the scene's nodes, and scrubbing the timeline changes the scenario."""

from __future__ import annotations

import re
from typing import Any
from urllib.parse import parse_qs

import httpx
import pytest
from playwright.sync_api import Page, expect

from tests.web.conftest import Site
from tests.web.pages import TIMEOUT_MS, api, query_of, sign_in

DRAWN = "id => performance.getEntriesByName('sw:canvas-drawn').some(e => e.detail.scenario === id)"


def wait_drawn(page: Page, scenario_id: int) -> None:
    page.wait_for_function(DRAWN, arg=scenario_id, timeout=TIMEOUT_MS)
    expect(page.get_by_test_id("scene-canvas").first).to_have_attribute(
        "data-drawn-scenario", str(scenario_id)
    )


@pytest.fixture(scope="module")
def worst(site: Site) -> list[dict[str, Any]]:
    """move_base's failure queue, worst first: the scenarios with the most to look at."""
    q = api(site, "/review/queue", dataset=site.dataset, planner="move_base", limit=5)
    assert q["count"] >= 5
    return q["data"]


def test_the_canvas_is_drawn_with_every_planner_and_its_scores(
    page: Page, site: Site, worst: list[dict[str, Any]]
) -> None:
    sid = worst[0]["id"]
    scene = api(site, f"/scenarios/{sid}/scene")
    page.goto(f"{site.url}/scenarios/{sid}")
    wait_drawn(page, sid)
    measure = page.evaluate(
        "id => performance.getEntriesByName('sw:page-to-canvas')"
        ".filter(e => e.detail.scenario === id).map(e => e.duration)",
        sid,
    )
    assert len(measure) == 1 and measure[0] > 0, measure
    expect(page.get_by_test_id("data-kind").first).to_have_text("SYNTHETIC")
    rows = page.get_by_test_id("plan-row")
    expect(rows).to_have_count(len(scene["plans"]))
    for plan in scene["plans"]:
        row = page.locator(f"[data-testid=plan-row][data-label='{plan['label']}']")
        want = "failed" if plan["hausdorff_m"] is None else f"{plan['hausdorff_m']:.2f} m"
        expect(row.locator("td").nth(1)).to_have_text(want)
        expect(row).to_contain_text(plan["status"])
        legend = page.get_by_test_id("legend").locator(f"[data-key='plan:{plan['label']}']")
        expect(legend).to_be_visible()
    # The synthetic bags have no camera: a placeholder says so.
    expect(page.get_by_test_id("camera-placeholder")).to_contain_text("no camera")
    # The canvas backs its CSS size at the device's pixel ratio.
    size = page.get_by_test_id("scene-canvas").evaluate(
        "c => [c.width, c.clientWidth, c.height, c.clientHeight, window.devicePixelRatio]"
    )
    assert size[0] == round(size[1] * size[4]) and size[2] == round(size[3] * size[4]), size


def test_toggling_a_planner_changes_the_url_and_the_legend(
    page: Page, site: Site, worst: list[dict[str, Any]]
) -> None:
    sid = worst[0]["id"]
    page.goto(f"{site.url}/scenarios/{sid}")
    wait_drawn(page, sid)
    first = page.get_by_test_id("plan-row").first.get_attribute("data-label")
    assert first
    legend = page.get_by_test_id("legend")
    expect(legend.locator(f"[data-key='plan:{first}']")).to_be_visible()
    page.keyboard.press("1")  # the first planner's digit
    expect(page).to_have_url(re.compile(r"[?&]planners="))
    assert first not in query_of(page)["planners"].split(",")
    expect(legend.locator(f"[data-key='plan:{first}']")).to_have_count(0)
    # The deep link keeps it hidden; its checkbox brings it back.
    page.reload()
    wait_drawn(page, sid)
    expect(legend.locator(f"[data-key='plan:{first}']")).to_have_count(0)
    # The URL is the state: a click navigates, and the box follows once the route has.
    page.get_by_label(f"show {first}").click()
    expect(page.get_by_label(f"show {first}")).to_be_checked()
    expect(legend.locator(f"[data-key='plan:{first}']")).to_be_visible()
    assert first in query_of(page)["planners"].split(",")
    # A layer toggle is in the URL too.
    page.locator("[name=layer-lidar]").click()
    expect(page.locator("[name=layer-lidar]")).not_to_be_checked()
    expect(page).to_have_url(re.compile(r"[?&]layers="))
    assert "lidar" not in query_of(page)["layers"].split(",")
    expect(legend.locator("[data-key=lidar]")).to_have_count(0)


def test_annotate_then_reload_the_deep_link_and_see_it(
    page: Page, site: Site, worst: list[dict[str, Any]]
) -> None:
    sid = worst[1]["id"]
    sign_in(page, site, "experimenter")
    page.goto(f"{site.url}/scenarios/{sid}?layers=demo,goal")
    wait_drawn(page, sid)
    tags = api(site, "/annotations/tags")["tags"]
    page.keyboard.press("a")
    form = page.get_by_role("form", name="New annotation")
    expect(form).to_be_visible()
    form.locator(f"input[name=tag][value='{tags[0]}']").check()
    form.locator("textarea[name=note]").fill("cuts inside the queue (browser test)")
    form.get_by_role("button", name="Add annotation").click()
    notes = page.get_by_test_id("annotation")
    expect(notes).to_have_count(1, timeout=TIMEOUT_MS)
    expect(notes.first).to_contain_text("cuts inside the queue (browser test)")
    deep_link = page.url
    page.goto("about:blank")
    page.goto(deep_link)
    wait_drawn(page, sid)
    expect(notes.first).to_contain_text(tags[0])
    expect(notes.first).to_contain_text("web-experimenter")
    stored = api(site, "/annotations", scenario_id=sid)["data"]
    assert [a["note"] for a in stored] == ["cuts inside the queue (browser test)"]
    # Its author edits it.
    notes.first.get_by_role("button", name="edit").click()
    edit = page.get_by_role("form", name="Edit annotation")
    edit.locator("textarea[name=note]").fill("edited note")
    edit.get_by_role("button", name="Save").click()
    expect(notes.first).to_contain_text("edited note")
    assert api(site, "/annotations", scenario_id=sid)["data"][0]["note"] == "edited note"


def test_a_viewer_sees_no_write_controls_and_the_api_refuses_them(
    page: Page, site: Site, worst: list[dict[str, Any]]
) -> None:
    sid = worst[0]["id"]
    sign_in(page, site, "viewer")
    page.goto(f"{site.url}/scenarios/{sid}")
    wait_drawn(page, sid)
    expect(page.get_by_test_id("annotations")).to_be_visible()
    expect(page.get_by_test_id("annotate")).to_have_count(0)
    expect(page.get_by_test_id("plan-now")).to_have_count(0)
    page.keyboard.press("a")
    expect(page.get_by_role("form", name="New annotation")).to_have_count(0)
    page.get_by_test_id("tab-3d").click()
    expect(page.get_by_test_id("view3d")).to_be_visible()
    expect(page.get_by_test_id("live-3d")).to_have_count(0)
    headers = {"Authorization": f"Bearer {site.tokens['viewer']}"}
    writes = [
        ("/annotations", {"scenario_id": sid, "tags": [], "note": "not allowed"}),
        ("/planners/straight_line/plan", {"scenario_id": sid, "parameters": {}}),
        (f"/scenarios/{sid}/view3d/live", None),
    ]
    for path, body in writes:
        r = httpx.post(f"{site.url}/api/v1{path}", json=body, headers=headers, timeout=30)
        assert r.status_code == 403, (path, r.status_code, r.text)
        assert r.json()["error"]["detail"]["role"] == "viewer"


def test_plan_now_adds_the_new_path_as_a_layer(
    page: Page, site: Site, worst: list[dict[str, Any]]
) -> None:
    sid = worst[2]["id"]
    sign_in(page, site, "experimenter")
    page.goto(f"{site.url}/scenarios/{sid}")
    wait_drawn(page, sid)
    panel = page.get_by_test_id("plan-now")
    panel.locator("summary").click()
    panel.locator("select[name=plan_planner]").select_option("straight_line")
    panel.locator("input[name=spacing_m]").fill("0.2")
    panel.get_by_role("button", name="Plan now").click()
    label = "straight_line now #1"
    row = page.locator(f"[data-testid=plan-row][data-label='{label}']")
    expect(row).to_be_visible(timeout=TIMEOUT_MS)
    expect(row).to_contain_text("spacing_m")
    expect(page.get_by_test_id("legend").locator(f"[data-key='plan:{label}']")).to_be_visible()
    r = httpx.post(
        f"{site.url}/api/v1/planners/straight_line/plan",
        json={"scenario_id": sid, "parameters": {"spacing_m": 0.2}},
        headers={"Authorization": f"Bearer {site.tokens['experimenter']}"},
        timeout=60,
    )
    want = r.json()["hausdorff"]
    expect(row.locator("td").nth(1)).to_have_text(f"{want:.2f} m")


def test_j_and_k_step_through_the_list_the_scenario_was_opened_from(page: Page, site: Site) -> None:
    page.goto(f"{site.url}/scenarios?dataset={site.dataset}&planner=move_base")
    first = page.get_by_test_id("queue-row").first.locator("a").first
    expect(first).to_be_visible(timeout=TIMEOUT_MS)
    first.click()
    expect(page).to_have_url(re.compile(r"/scenarios/\d+\?.*list="), timeout=TIMEOUT_MS)
    q = query_of(page)
    assert q["at"] == "0"
    listed = parse_qs(q["list"])
    queue = api(site, "/review/queue", **{k: v[0] for k, v in listed.items()}, limit=3)
    ids = [it["id"] for it in queue["data"]]
    assert page.url.split("?")[0].endswith(f"/scenarios/{ids[0]}")
    wait_drawn(page, ids[0])
    page.keyboard.press("j")
    expect(page).to_have_url(re.compile(rf"/scenarios/{ids[1]}\?.*at=1"))
    wait_drawn(page, ids[1])
    expect(page.get_by_test_id("list-position")).to_contain_text(f"2 / {queue['count']}")
    page.keyboard.press("j")
    expect(page).to_have_url(re.compile(rf"/scenarios/{ids[2]}\?.*at=2"))
    wait_drawn(page, ids[2])
    page.keyboard.press("k")
    expect(page).to_have_url(re.compile(rf"/scenarios/{ids[1]}\?.*at=1"))
    assert parse_qs(query_of(page)["list"]) == listed


def test_the_3d_tab_holds_the_scene_nodes(
    page: Page, site: Site, worst: list[dict[str, Any]]
) -> None:
    sid = worst[0]["id"]
    scene = api(site, f"/scenarios/{sid}/scene")
    page.goto(f"{site.url}/scenarios/{sid}?tab=3d")
    frame_el = page.get_by_test_id("view3d-frame")
    expect(frame_el).to_be_visible(timeout=90_000)
    frame = frame_el.element_handle().content_frame()
    assert frame is not None
    frame.wait_for_function(
        "() => window.__viserMutable && window.__viserMutable.nodeRefFromName"
        " && '/demo' in window.__viserMutable.nodeRefFromName",
        timeout=90_000,
    )
    names = set(frame.evaluate("Object.keys(window.__viserMutable.nodeRefFromName)"))
    want = {"/grid", "/demo", "/goal", "/robot"}
    want |= {f"/plans/{p['label']}" for p in scene["plans"] if p["path_stored"]}
    if scene["lidar"]:
        want.add("/lidar/scan_00")
    assert want <= names, sorted(want - names)


def test_scrubbing_the_timeline_changes_the_scenario(page: Page, site: Site) -> None:
    [bag, *_] = api(site, "/bags", dataset=site.dataset)["data"]
    tl = api(site, f"/bags/{bag['id']}/timeline")
    ids = tl["scenario_ids"]
    page.goto(f"{site.url}/bags/{bag['id']}")
    expect(page.get_by_test_id("data-kind").first).to_have_text("SYNTHETIC", timeout=TIMEOUT_MS)
    current = page.get_by_test_id("timeline-current")
    expect(current).to_have_attribute("data-scenario", str(ids[0]))
    canvas = page.get_by_test_id("scene-canvas")
    expect(canvas).to_have_attribute("data-drawn-scenario", str(ids[0]), timeout=TIMEOUT_MS)
    expect(page.get_by_test_id("strips").locator("svg")).to_have_count(len(tl["planners"]))
    scrubber = page.get_by_test_id("scrubber")
    scrubber.focus()
    for _ in range(5):
        page.keyboard.press("ArrowRight")
    expect(current).to_have_attribute("data-scenario", str(ids[5]))
    expect(page).to_have_url(re.compile(rf"[?&]s={ids[5]}\b"))
    expect(canvas).to_have_attribute("data-drawn-scenario", str(ids[5]), timeout=TIMEOUT_MS)
    page.keyboard.press("End")
    expect(current).to_have_attribute("data-scenario", str(ids[-1]))
    expect(canvas).to_have_attribute("data-drawn-scenario", str(ids[-1]), timeout=TIMEOUT_MS)
    # Playing at 4x moves on from the start by itself.
    page.keyboard.press("Home")
    expect(current).to_have_attribute("data-scenario", str(ids[0]))
    page.get_by_test_id("play-4x").click()
    expect(current).not_to_have_attribute("data-scenario", str(ids[0]), timeout=TIMEOUT_MS)
