"""The dashboard's build served at / (server/api/web.py): files, history fallback, the API
left alone, and a page saying how to build when there is no build."""

from __future__ import annotations

from pathlib import Path

import pytest
from fastapi.testclient import TestClient

from tests.api.conftest import assert_error

ROOT = "http://testserver"


def _client(dist: Path) -> TestClient:
    from server.api import web
    from server.api.config import ApiSettings
    from server.api.main import create_app

    app = create_app(ApiSettings(run_jobs=False))
    # The dashboard route reads its folder when installed: point a fresh app at `dist`.
    app.router.routes = [r for r in app.router.routes if not isinstance(r, web._DashboardRoute)]
    web.install(app, "/api/v1", dist)
    return TestClient(app, base_url=ROOT)


@pytest.fixture
def dist(tmp_path: Path) -> Path:
    d = tmp_path / "web_dist"
    (d / "assets").mkdir(parents=True)
    (d / "index.html").write_text("<!doctype html><title>dash</title><div id=root></div>")
    (d / "assets" / "index-abc123.js").write_text("console.log('dash')")
    (d / "robots.txt").write_text("User-agent: *")
    (tmp_path / "secret.txt").write_text("outside the build")
    return d


def test_every_dashboard_route_is_index_html(env, dist) -> None:
    with _client(dist) as c:
        for path in ("/", "/scenarios", "/scenarios/812?planners=move_base", "/bags/3", "/x/y/z"):
            r = c.get(path)
            assert r.status_code == 200, path
            assert r.text.startswith("<!doctype html><title>dash</title>"), path
            assert r.headers["cache-control"] == "no-cache"


def test_build_files_are_served_and_assets_cached_for_good(env, dist) -> None:
    with _client(dist) as c:
        r = c.get("/assets/index-abc123.js")
        assert r.status_code == 200 and r.text == "console.log('dash')"
        assert "immutable" in r.headers["cache-control"]
        assert c.get("/robots.txt").text == "User-agent: *"
        # No way out of the build folder: a dashboard route, never the file.
        for path in ("/../secret.txt", "/%2e%2e/secret.txt", "/assets/../../secret.txt"):
            assert "outside the build" not in c.get(path).text, path


def test_the_api_is_left_alone(env, dist, tokens) -> None:
    with _client(dist) as c:
        assert_error(c.get("/api/v1/nope"), 404, "not_found")
        assert_error(c.get("/api/v1"), 404, "not_found")
        r = c.get("/api/v1/planners/straight_line/plan")  # a POST-only path: still 405
        assert_error(r, 405, "method_not_allowed")
        assert r.headers["allow"] == "POST"
        assert c.get("/api/v1/datasets").status_code == 200
        assert c.get("/healthz").json()["status"] == "ok"
        assert_error(c.post("/scenarios"), 405, "method_not_allowed")  # the dashboard: GET only


def test_without_a_build_the_dashboard_says_how_to_build(env, tmp_path) -> None:
    with _client(tmp_path / "never-built") as c:
        r = c.get("/scenarios/3")
        assert r.status_code == 503
        assert r.headers["content-type"].startswith("text/html")
        assert "make web" in r.text and "/api/v1/docs" in r.text
        assert c.get("/api/v1/datasets").status_code == 200
