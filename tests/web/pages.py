"""What the browser tests share: reading the API beside the page, the page's query, signing in."""

from __future__ import annotations

from typing import Any
from urllib.parse import parse_qs, urlparse

import httpx
from playwright.sync_api import Page, expect

from tests.web.conftest import Site

# Generous: the suite runs on 2 cores beside a real server, its planners and Chromium, and
# Playwright's 5 s default for expect() timed out under load where the page was only slow.
TIMEOUT_MS = 30_000
expect.set_options(timeout=TIMEOUT_MS)


def api(site: Site, path: str, **params: Any) -> Any:
    """``GET /api/v1{path}`` from the test (no browser), asserting 200."""
    r = httpx.get(f"{site.url}/api/v1{path}", params=params, timeout=60)
    assert r.status_code == 200, r.text
    return r.json()


def query_of(page: Page) -> dict[str, str]:
    """The page URL's query parameters (first value of each)."""
    return {k: v[0] for k, v in parse_qs(urlparse(page.url).query).items()}


def sign_in(page: Page, site: Site, role: str) -> None:
    """Sign in through the sign-in page with the fixture's token of ``role``."""
    page.goto(f"{site.url}/sign-in")
    page.get_by_label("API token").fill(site.tokens[role])
    page.get_by_role("button", name="Sign in").click()
    expect(page.get_by_test_id("who")).to_contain_text(f"web-{role} ({role})", timeout=TIMEOUT_MS)
