from __future__ import annotations

from tests.api.conftest import assert_error


def test_list_detail_and_filter(client) -> None:
    body = client.get("/bags", params={"dataset": "sim"}).json()
    assert body["count"] == 1
    [bag] = body["data"]
    assert bag["robot"] == "jackal" and bag["has_lidar"] is True and bag["synthetic"] is True
    assert bag["duration_s"] > 20 and bag["n_scenarios"] > 0
    assert isinstance(bag["tags"], list) and isinstance(bag["situations"], list)
    assert client.get(f"/bags/{bag['id']}").json() == bag
    assert client.get("/bags").json()["count"] == 1


def test_404(client) -> None:
    assert_error(client.get("/bags/999"), 404, "not_found")
    assert_error(client.get("/bags", params={"dataset": "nope"}), 404, "not_found")
