"""The dashboard in Chromium against a real server: overview, failure queue, sample stepping,
jobs, sign-in and the deep links of every route."""

from __future__ import annotations

import csv
import io
import re

from playwright.sync_api import Page, expect

from tests.web.conftest import Site
from tests.web.pages import TIMEOUT_MS, api, query_of, sign_in


def visible_hausdorff(page: Page) -> list[float]:
    cells = page.get_by_test_id("hausdorff")
    expect(cells.first).to_be_visible(timeout=TIMEOUT_MS)
    values = cells.evaluate_all("els => els.map(e => e.dataset.value)")
    return [float("inf") if v == "inf" else float(v) for v in values]


def test_overview_shows_the_planner_table_cdf_grid_and_synthetic(page: Page, site: Site) -> None:
    page.goto(f"{site.url}/?dataset={site.dataset}")
    table = page.get_by_test_id("planner-table")
    expect(table).to_be_visible(timeout=TIMEOUT_MS)
    compliance = api(site, "/results/compliance", dataset=site.dataset)
    for row in compliance["data"]:
        tr = table.locator("tbody tr", has_text=row["label"])
        expect(tr).to_contain_text(str(row["total"]["n"]))
        expect(tr).to_contain_text(f"{row['total']['pct_compliant']:.1f} %")
    expect(page.get_by_test_id("data-kind")).to_have_text("SYNTHETIC")
    expect(page.get_by_test_id("cdf").locator("path")).to_have_count(len(compliance["data"]))
    if any(r["per_tag"] or r["per_situation"] for r in compliance["data"]):
        expect(page.get_by_test_id("tag-grid")).to_be_visible()


def test_worst_failures_open_the_list_sorted_worst_first(page: Page, site: Site) -> None:
    page.goto(f"{site.url}/?dataset={site.dataset}")
    page.get_by_test_id("worst-move_base").click()
    expect(page).to_have_url(re.compile(r"/scenarios\?.*planner=move_base"), timeout=TIMEOUT_MS)
    expect(page.get_by_test_id("queue-count")).to_contain_text("worst first")
    shown = visible_hausdorff(page)
    assert len(shown) >= 10 and shown == sorted(shown, reverse=True), shown
    q = query_of(page)
    want = api(site, "/review/queue", dataset=site.dataset, planner="move_base",
               planner_config_id=q["planner_config_id"], limit=len(shown))  # fmt: skip
    ids = page.get_by_test_id("queue-row").locator("a").first
    expect(ids).to_have_text(f"#{want['data'][0]['id']}")
    expect(page.get_by_test_id("data-kind")).to_have_text("SYNTHETIC")


def test_a_cdf_region_opens_its_scenarios(page: Page, site: Site) -> None:
    page.goto(f"{site.url}/?dataset={site.dataset}")
    cdf = page.get_by_test_id("cdf")
    expect(cdf).to_be_visible(timeout=TIMEOUT_MS)
    box = cdf.bounding_box()
    assert box is not None
    # Left of ε (x = 0.3 m of 10 m), half-way up: the compliant region of the nearest curve.
    x = box["x"] + box["width"] * (48 + 0.03 * 576) / 640
    y = box["y"] + box["height"] * (12 + 0.5 * 268) / 320
    page.mouse.click(x, y)
    expect(page).to_have_url(re.compile(r"/scenarios\?.*outcome=compliant"), timeout=TIMEOUT_MS)
    q = query_of(page)
    assert q["planner"] in {"move_base", "straight_line"}
    assert all(h <= 1.0 for h in visible_hausdorff(page))
    want = api(site, "/review/queue", dataset=site.dataset, planner=q["planner"],
               planner_config_id=q["planner_config_id"], outcome="compliant", limit=1)  # fmt: skip
    expect(page.get_by_test_id("queue-count")).to_contain_text(f"{want['count']} scenario")


def test_filters_live_in_the_url_and_survive_a_reload(page: Page, site: Site) -> None:
    page.goto(f"{site.url}/scenarios?dataset={site.dataset}")
    expect(page.get_by_test_id("queue-count")).to_contain_text(
        "by bag and time", timeout=TIMEOUT_MS
    )
    page.locator("select[name=planner]").select_option("move_base")
    page.locator("select[name=outcome]").select_option("not_compliant")
    page.locator("input[name=hausdorff_min]").fill("0.5")
    page.locator("select[name=vs_planner]").select_option("straight_line")
    page.locator("input[name=vs_hausdorff_max]").fill("1")
    expect(page).to_have_url(re.compile(r"vs_hausdorff_max=1"))
    params = {"planner": "move_base", "outcome": "not_compliant", "hausdorff_min": "0.5",
              "vs_planner": "straight_line", "vs_hausdorff_max": "1"}  # fmt: skip
    assert params.items() <= query_of(page).items()
    want = api(site, "/review/queue", dataset=site.dataset, **params, limit=1)["count"]
    count = page.get_by_test_id("queue-count")
    expect(count).to_contain_text(f"{want} scenario")
    page.reload()
    expect(count).to_contain_text(f"{want} scenario", timeout=TIMEOUT_MS)
    expect(page.locator("select[name=planner]")).to_have_value("move_base")
    expect(page.locator("select[name=outcome]")).to_have_value("not_compliant")
    expect(page.locator("input[name=hausdorff_min]")).to_have_value("0.5")
    expect(page.locator("select[name=vs_planner]")).to_have_value("straight_line")
    assert params.items() <= query_of(page).items()


def test_j_and_k_step_through_a_seeded_sample(page: Page, site: Site) -> None:
    page.goto(f"{site.url}/scenarios?dataset={site.dataset}&planner=move_base")
    expect(page.get_by_test_id("queue-count")).to_contain_text("worst first", timeout=TIMEOUT_MS)
    page.locator("input[name=sample_n]").fill("5")
    page.locator("input[name=seed]").fill("7")
    page.get_by_role("button", name="Sample", exact=True).click()
    want = [
        i["id"]
        for i in api(
            site, "/review/sample", dataset=site.dataset, planner="move_base", n=5, seed=7
        )["data"]  # fmt: skip
    ]
    current = page.get_by_test_id("sample-current")
    position = page.get_by_test_id("sample-position")
    expect(current).to_have_attribute("data-scenario", str(want[0]), timeout=TIMEOUT_MS)
    expect(position).to_have_text("1 / 5")
    page.keyboard.press("j")
    expect(current).to_have_attribute("data-scenario", str(want[1]))
    expect(position).to_have_text("2 / 5")
    page.keyboard.press("k")
    page.keyboard.press("k")
    expect(current).to_have_attribute("data-scenario", str(want[4]))  # wraps round
    expect(page).to_have_url(re.compile(r"sample=5.*seed=7.*i=4"))
    page.reload()  # the sample and the position are in the URL too
    expect(current).to_have_attribute("data-scenario", str(want[4]), timeout=TIMEOUT_MS)
    expect(page.get_by_test_id("tally")).to_contain_text("(not annotated)")
    with page.expect_download() as dl:
        page.get_by_role("button", name="Export tally as CSV").click()
    text = open(dl.value.path(), encoding="utf-8").read()
    rows = list(csv.DictReader(io.StringIO(text)))
    assert rows and rows[0]["sample_size"] == "5" and rows[0]["seed"] == "7", text
    page.keyboard.press("Enter")
    expect(page).to_have_url(re.compile(rf"/scenarios/{want[4]}(\?|$)"))
    expect(page.get_by_role("heading", name=f"Scenario #{want[4]}")).to_be_visible()


def test_a_job_starts_shows_progress_and_is_cancelled(page: Page, site: Site) -> None:
    sign_in(page, site, "admin")
    page.goto(f"{site.url}/jobs?dataset={site.dataset}")
    form = page.get_by_role("form", name="Start an evaluation")
    expect(form).to_be_visible(timeout=TIMEOUT_MS)
    # Planners not scored yet, so every (scenario, configuration) runs: long enough to cancel.
    for name in ("cohan", "human_aware", "move_base_social"):
        form.get_by_label(name, exact=True).check()
    form.get_by_role("button", name="Start evaluation").click()
    status = form.get_by_role("status")
    expect(status).to_contain_text("queued", timeout=TIMEOUT_MS)
    job_id = int(re.search(r"#(\d+)", status.inner_text()).group(1))  # type: ignore[union-attr]
    row = page.get_by_test_id(f"job-{job_id}")
    # Live progress from the event stream: some work done, not all of it.
    expect(row.get_by_test_id("job-progress")).to_have_text(
        re.compile(r"^[1-9]\d* / \d+$"), timeout=60_000
    )
    row.get_by_role("button", name="Cancel").click()
    expect(row.get_by_test_id("job-status")).to_have_text("cancelled", timeout=60_000)
    job = api(site, f"/jobs/{job_id}")
    assert job["status"] == "cancelled" and 0 < job["n_done"] < job["n_total"], job
    expect(row.get_by_role("button", name="Cancel")).to_have_count(0)


def test_a_viewer_sees_no_job_controls(page: Page, site: Site) -> None:
    sign_in(page, site, "viewer")
    page.goto(f"{site.url}/jobs")
    expect(page.get_by_test_id("jobs-readonly")).to_be_visible(timeout=TIMEOUT_MS)
    expect(page.get_by_role("form", name="Start an evaluation")).to_have_count(0)
    expect(page.get_by_role("button", name="Cancel")).to_have_count(0)


def test_scenario_and_bag_routes_are_deep_links(page: Page, site: Site) -> None:
    item = api(site, "/review/queue", dataset=site.dataset, planner="move_base", limit=1)["data"][0]
    page.goto(f"{site.url}/scenarios/{item['id']}")
    expect(page.get_by_role("heading", name=f"Scenario #{item['id']}")).to_be_visible(
        timeout=TIMEOUT_MS
    )
    expect(page.get_by_test_id("data-kind").first).to_have_text("SYNTHETIC")
    page.goto(f"{site.url}/bags/{item['bag_id']}")
    expect(page.get_by_role("heading", name=re.compile(re.escape(item["bag"])))).to_be_visible(
        timeout=TIMEOUT_MS
    )
    expect(page.get_by_test_id("data-kind").first).to_have_text("SYNTHETIC")
    r = page.request.get(f"{site.url}/api/v1/no-such-route")
    assert r.status == 404 and r.json()["error"]["code"] == "not_found"


def test_the_help_overlay_lists_the_shortcuts(page: Page, site: Site) -> None:
    page.goto(f"{site.url}/?dataset={site.dataset}")
    expect(page.get_by_test_id("planner-table")).to_be_visible(timeout=TIMEOUT_MS)
    page.keyboard.press("?")
    dialog = page.get_by_role("dialog", name="Keyboard shortcuts")
    expect(dialog).to_be_visible()
    expect(dialog).to_contain_text("next / previous scenario of the sample")
    page.keyboard.press("Escape")
    expect(dialog).to_have_count(0)
