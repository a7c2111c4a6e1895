from __future__ import annotations

from tests.api.conftest import assert_error


def test_list_and_detail(client) -> None:
    r = client.get("/datasets")
    assert r.status_code == 200
    body = r.json()
    assert body["count"] == 1
    [ds] = body["data"]
    assert ds["name"] == "sim" and ds["n_bags"] == 1 and ds["n_scenarios"] > 0
    assert ds["synthetic"] is True
    assert client.get(f"/datasets/{ds['id']}").json() == ds


def test_404_and_422(client) -> None:
    assert_error(client.get("/datasets/999"), 404, "not_found")
    err = assert_error(client.get("/datasets/abc"), 422, "validation_error")
    assert err["detail"][0]["loc"] == ["path", "id"]
