"""Roles, write protection, non-loopback reads, and the token CLI."""

from __future__ import annotations

import hashlib

from sqlmodel import Session, select
from typer.testing import CliRunner

from server.db.models import ApiToken
from tests.api.conftest import assert_error, auth, make_client


def _plan(c, headers=None):  # noqa: ANN001, ANN202
    sid = c.get("/scenarios").json()["data"][0]["id"]  # loopback: reads are open
    return c.post("/planners/straight_line/plan", json={"scenario_id": sid}, headers=headers)


def test_writes_need_a_token(client, tokens) -> None:
    r = _plan(client)
    assert_error(r, 401, "unauthorized")
    assert r.headers["www-authenticate"] == "Bearer"
    assert_error(_plan(client, {"Authorization": "Basic abc"}), 401, "unauthorized")


def test_roles(client, tokens) -> None:
    err = assert_error(_plan(client, auth(tokens["viewer"])), 403, "forbidden")
    assert err["detail"] == {"role": "viewer", "needed": "experimenter"}
    assert _plan(client, auth(tokens["experimenter"])).status_code == 200
    assert _plan(client, auth(tokens["admin"])).status_code == 200


def test_revoked_and_unknown_tokens(client, tokens) -> None:
    assert_error(client.get("/datasets", headers=auth(tokens["revoked"])), 401, "unauthorized")
    assert_error(client.get("/datasets", headers=auth("not-a-token")), 401, "unauthorized")


def test_loopback_reads_are_open(client) -> None:
    assert client.get("/datasets").status_code == 200


def test_non_loopback_reads_need_a_token(env, tokens) -> None:
    with make_client(host="0.0.0.0") as c:
        assert_error(c.get("/datasets"), 401, "unauthorized")
        assert c.get("/datasets", headers=auth(tokens["viewer"])).status_code == 200
        assert c.get("http://testserver/healthz").status_code == 200  # liveness stays open
    with make_client(host="::1") as c:
        assert c.get("/datasets").status_code == 200


def test_last_used_recorded(env, client, tokens) -> None:
    client.get("/datasets", headers=auth(tokens["admin"]))
    digest = hashlib.sha256(tokens["admin"].encode()).hexdigest()
    with Session(env.engine) as s:
        row = s.exec(select(ApiToken).where(ApiToken.token_hash == digest)).one()
    assert row.last_used_at is not None and row.role == "admin"


def test_token_cli(env) -> None:
    from server.cli import app

    runner = CliRunner()
    r = runner.invoke(app, ["token", "create", "--name", "cli-tok", "--role", "experimenter"])
    assert r.exit_code == 0, r.output
    token = r.stdout.strip().splitlines()[-1]
    assert len(token) >= 40
    with Session(env.engine) as s:
        row = s.exec(select(ApiToken).where(ApiToken.name == "cli-tok")).one()
    assert row.token_hash == hashlib.sha256(token.encode()).hexdigest()
    assert token not in row.token_hash and row.role == "experimenter"
    listed = runner.invoke(app, ["token", "list", "--json"])
    assert listed.exit_code == 0 and token not in listed.stdout and "cli-tok" in listed.stdout
    assert runner.invoke(app, ["token", "create", "--name", "cli-tok"]).exit_code == 2
    assert runner.invoke(app, ["token", "create", "--name", "x", "--role", "god"]).exit_code == 2
    with make_client() as c:
        assert _plan(c, auth(token)).status_code == 200
        assert runner.invoke(app, ["token", "revoke", "--name", "cli-tok"]).exit_code == 0
        assert_error(_plan(c, auth(token)), 401, "unauthorized")
    assert runner.invoke(app, ["token", "revoke", "--name", "nope"]).exit_code == 2
