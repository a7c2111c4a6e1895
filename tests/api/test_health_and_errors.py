"""healthz, the one error format, body size limit, OpenAPI ids."""

from __future__ import annotations

from tests.api.conftest import HEALTHZ, assert_error, auth, make_client
from tests.db.test_migrate import head_revision


def test_healthz(client) -> None:
    r = client.get(HEALTHZ)
    assert r.status_code == 200
    assert r.json() == {"status": "ok", "database": "ok", "revision": head_revision()}


def test_unknown_route_is_404_in_error_format(client) -> None:
    assert_error(client.get("/nope"), 404, "not_found")


def test_method_not_allowed_in_error_format(client) -> None:
    assert_error(client.delete(HEALTHZ), 405, "method_not_allowed")


def test_oversized_body_is_413(env, tokens) -> None:
    with make_client(max_body_bytes=100) as c:
        body = {"scenario_id": 1, "parameters": {"x": "y" * 200}}
        r = c.post("/planners/straight_line/plan", json=body, headers=auth(tokens["experimenter"]))
        assert_error(r, 413, "payload_too_large")


def test_the_api_lives_under_api_v1_and_healthz_at_the_root(client) -> None:
    assert client.get("http://testserver/api/v1/docs").status_code == 200
    assert client.get("http://testserver/api/v1/openapi.json").status_code == 200
    assert_error(client.get("http://testserver/api/v1/healthz"), 404, "not_found")
    assert_error(client.get("/datasets/abc/nope"), 404, "not_found")
    paths = client.get("/openapi.json").json()["paths"]
    assert "/healthz" in paths
    assert all(p.startswith("/api/v1/") for p in paths if p != "/healthz"), sorted(paths)


def test_openapi_operation_ids(client) -> None:
    spec = client.get("/openapi.json").json()
    assert spec["info"]["title"] == "Sidewalk"
    ids = {op["operationId"] for path in spec["paths"].values() for op in path.values()}
    assert {"scenarios-read_scenarios", "planners-create_plan", "results-read_cdf"} <= ids


def test_cors_closed_by_default(client) -> None:
    r = client.get("/datasets", headers={"Origin": "http://evil.example"})
    assert "access-control-allow-origin" not in r.headers


def test_cors_open_when_configured(env) -> None:
    with make_client(cors_origins=["http://ok.example"]) as c:
        r = c.get("/datasets", headers={"Origin": "http://ok.example"})
        assert r.headers["access-control-allow-origin"] == "http://ok.example"


def test_oversized_streamed_body_without_content_length_is_413(env, tokens) -> None:
    def chunks():  # noqa: ANN202 — httpx sends a generator chunked, with no Content-Length
        yield b'{"scenario_id": 1, "parameters": {"x": "'
        for _ in range(20):
            yield b"y" * 50
        yield b'"}}'

    with make_client(max_body_bytes=100) as c:
        r = c.post(
            "/annotations",
            content=chunks(),
            headers={**auth(tokens["experimenter"]), "Content-Type": "application/json"},
        )
        assert "content-length" not in {k.lower() for k in r.request.headers}
        assert_error(r, 413, "payload_too_large")
