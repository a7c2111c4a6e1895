"""Each role is denied what it may not do; the token resource is admin-only."""

from __future__ import annotations

import pytest

from server.usecases.tokens import ROLES
from tests.api.conftest import assert_error, auth

JOB = {"dataset": "sim", "planners": [{"name": "straight_line", "params": {"spacing_m": 0.5}}]}

# (method, path, JSON body, the least role that may do it)
ACTIONS = [
    ("POST", "/annotations", {"scenario_id": 1, "tags": ["other"], "note": "x"}, "experimenter"),
    ("POST", "/planners/straight_line/plan", {"scenario_id": 1}, "experimenter"),
    ("POST", "/jobs", JOB, "admin"),
    ("POST", "/jobs/1/cancel", None, "admin"),
    ("POST", "/datasets/import", {"path": "x", "dataset": "x"}, "admin"),
    ("GET", "/datasets/roots", None, "admin"),
    ("GET", "/tokens", None, "admin"),
    ("POST", "/tokens", {"name": "new-one", "role": "viewer"}, "admin"),
    ("DELETE", "/tokens/someone", None, "admin"),
]


@pytest.mark.parametrize(("method", "path", "body", "least"), ACTIONS)
def test_lower_roles_are_denied(client, tokens, method, path, body, least) -> None:
    for role in ROLES[: ROLES.index(least)]:
        r = client.request(method, path, json=body, headers=auth(tokens[role]))
        err = assert_error(r, 403, "forbidden")
        assert least in err["message"] and role in err["message"]
    assert_error(client.request(method, path, json=body), 401, "unauthorized")
    r = client.request(method, path, json=body, headers=auth(tokens["revoked"]))
    assert_error(r, 401, "unauthorized")
    allowed = client.request(method, path, json=body, headers=auth(tokens[least]))
    # Allowed past the role check (it may still fail for its own reasons, e.g. no data roots).
    assert allowed.status_code != 401, allowed.text
    assert allowed.status_code != 403 or allowed.json()["error"]["code"] != "forbidden"


def test_token_lifecycle_over_the_api(client, tokens) -> None:
    admin = auth(tokens["admin"])
    r = client.post("/tokens", json={"name": "tablet-7", "role": "experimenter"}, headers=admin)
    assert r.status_code == 201, r.text
    created = r.json()
    secret = created.pop("token")
    assert len(secret) >= 40 and created["role"] == "experimenter" and not created["revoked"]
    listed = client.get("/tokens", headers=admin).json()
    assert "tablet-7" in {t["name"] for t in listed["data"]}
    assert all("token" not in t and "token_hash" not in t for t in listed["data"])
    # The new token works, with its role.
    body = {"scenario_id": 1, "tags": ["other"], "note": "from the tablet"}
    ok = client.post("/annotations", json=body, headers=auth(secret))
    assert ok.status_code == 201 and ok.json()["author"] == "tablet-7"
    assert_error(client.get("/tokens", headers=auth(secret)), 403, "forbidden")
    # Duplicate name, unknown role, self-revocation, unknown name.
    dup = client.post("/tokens", json={"name": "tablet-7", "role": "viewer"}, headers=admin)
    assert_error(dup, 409, "conflict")
    bad = client.post("/tokens", json={"name": "t8", "role": "root"}, headers=admin)
    assert "viewer" in assert_error(bad, 422, "validation_error")["message"]
    me = next(t["name"] for t in listed["data"] if t["name"].startswith("admin-"))
    assert_error(client.delete(f"/tokens/{me}", headers=admin), 409, "conflict")
    assert_error(client.delete("/tokens/nobody", headers=admin), 404, "not_found")
    # Revoke: the token stops working at once.
    gone = client.delete("/tokens/tablet-7", headers=admin)
    assert gone.status_code == 200 and gone.json()["revoked"] is True
    assert_error(client.post("/annotations", json=body, headers=auth(secret)), 401, "unauthorized")
