"""Cookie sessions: sign in with a token, the cookie's attributes, the Origin check on writes,
sign-out, expiry and revocation, and reads on a LAN address."""

from __future__ import annotations

from datetime import UTC, datetime, timedelta

import pytest
from sqlmodel import Session, col, func, select

from server.api.deps import SESSION_COOKIE
from server.db.models import Annotation, WebSession
from server.usecases.tokens import hash_token
from tests.api.conftest import Env, assert_error, auth, make_client

SELF = "http://testserver"  # the TestClient's origin
EVIL = "http://evil.example"


def _sign_in(client, token: str, origin: str | None = SELF):  # noqa: ANN001, ANN202
    headers = {"Origin": origin} if origin else {}
    return client.post("/session", json={"token": token}, headers=headers)


def _annotations(env: Env, note: str) -> int:
    with Session(env.engine) as s:  # type: ignore[arg-type]
        return s.exec(select(func.count(col(Annotation.id))).where(Annotation.note == note)).one()


def test_sign_in_sets_an_httponly_strict_cookie_and_stores_only_its_hash(env, tokens) -> None:
    with make_client() as c:
        r = _sign_in(c, tokens["experimenter"])
        assert r.status_code == 200, r.text
        body = r.json()
        assert body["authenticated"] and body["auth"] == "cookie"
        assert body["role"] == "experimenter" and body["can_annotate"]
        cookie = r.headers["set-cookie"]
        attrs = {a.strip().split("=")[0].lower() for a in cookie.split(";")}
        assert {"httponly", "samesite", "path", "max-age"} <= attrs
        assert "samesite=strict" in cookie.lower() and "path=/" in cookie.lower()
        assert "secure" not in attrs  # plain http here; set over https
        secret = c.cookies[SESSION_COOKIE]
        assert secret != tokens["experimenter"]
        with Session(env.engine) as s:  # type: ignore[arg-type]
            rows = s.exec(select(WebSession)).all()
        assert hash_token(secret) in {w.session_hash for w in rows}
        assert all(secret not in (w.session_hash, str(w.token_id)) for w in rows)

        me = c.get("/session")  # no Authorization header: the cookie speaks
        assert me.status_code == 200
        assert me.json()["auth"] == "cookie" and me.json()["name"] == body["name"]


@pytest.mark.parametrize("which", ["unknown", "revoked"])
def test_sign_in_with_a_bad_token_is_401_and_sets_nothing(env, tokens, which) -> None:
    token = "not-a-token" if which == "unknown" else tokens["revoked"]
    with make_client() as c:
        r = _sign_in(c, token)
        assert_error(r, 401, "unauthorized")
        assert "set-cookie" not in r.headers and SESSION_COOKIE not in c.cookies


def test_a_cross_site_form_post_with_a_valid_cookie_is_refused(env, tokens) -> None:
    sid = 1
    with make_client() as c:
        assert _sign_in(c, tokens["experimenter"]).status_code == 200
        # What a page on another site can make a browser send: a form post, with the cookie.
        r = c.post(
            "/annotations",
            content=f"scenario_id={sid}&tags=other&note=csrf".encode(),
            headers={"Content-Type": "application/x-www-form-urlencoded", "Origin": EVIL},
        )
        err = assert_error(r, 403, "cross_site_refused")
        assert EVIL in err["message"] and err["detail"]["origin"] == EVIL
        assert _annotations(env, "csrf") == 0

        # The dashboard's own page: same origin, the same cookie.
        body = {"scenario_id": sid, "tags": ["other"], "note": "same-origin"}
        r = c.post("/annotations", json=body, headers={"Origin": SELF})
        assert r.status_code == 201, r.text
        assert r.json()["author"] == c.get("/session").json()["name"]
        # No Origin: the Referer's origin decides.
        r = c.post(
            "/annotations",
            json={**body, "note": "by-referer"},
            headers={"Referer": f"{SELF}/scenarios/{sid}"},
        )
        assert r.status_code == 201, r.text
        r = c.post(
            "/annotations",
            json={**body, "note": "evil-referer"},
            headers={"Referer": f"{EVIL}/page"},
        )
        assert_error(r, 403, "cross_site_refused")
        # Neither header with a cookie: refused, naming what to send.
        r = c.post("/annotations", json={**body, "note": "no-origin"})
        assert "Origin or Referer" in assert_error(r, 403, "cross_site_refused")["message"]
        assert _annotations(env, "evil-referer") == _annotations(env, "no-origin") == 0


def test_the_bearer_header_needs_no_origin(env, tokens) -> None:
    body = {"scenario_id": 1, "tags": ["other"], "note": "tab-only"}
    with make_client() as c:
        r = c.post("/annotations", json=body, headers=auth(tokens["experimenter"]))
        assert r.status_code == 201, r.text


def test_trusted_origins_are_accepted(env, tokens) -> None:
    proxy = "https://sidewalk.lab.example"
    body = {"scenario_id": 1, "tags": ["other"], "note": "via-proxy"}
    with make_client(trusted_origins=[proxy + "/"]) as c:
        assert _sign_in(c, tokens["experimenter"], origin=proxy).status_code == 200
        r = c.post("/annotations", json=body, headers={"Origin": proxy})
        assert r.status_code == 201, r.text


def test_sign_in_from_another_site_is_refused(env, tokens) -> None:
    with make_client() as c:
        assert_error(_sign_in(c, tokens["admin"], origin=EVIL), 403, "cross_site_refused")
        assert SESSION_COOKIE not in c.cookies
        # A script (curl) sends no Origin: allowed, it holds the token anyway.
        assert _sign_in(c, tokens["admin"], origin=None).status_code == 200


def test_a_viewer_session_may_not_write(env, tokens) -> None:
    with make_client() as c:
        assert _sign_in(c, tokens["viewer"]).status_code == 200
        body = {"scenario_id": 1, "tags": ["other"], "note": "viewer"}
        r = c.post("/annotations", json=body, headers={"Origin": SELF})
        assert assert_error(r, 403, "forbidden")["detail"]["role"] == "viewer"


def test_sign_out_ends_the_session(env, tokens) -> None:
    with make_client() as c:
        assert _sign_in(c, tokens["experimenter"]).status_code == 200
        secret = c.cookies[SESSION_COOKIE]
        # Signing out is a write too: another site may not sign you out.
        assert_error(c.delete("/session", headers={"Origin": EVIL}), 403, "cross_site_refused")
        r = c.delete("/session", headers={"Origin": SELF})
        assert r.status_code == 204
        assert "max-age=0" in r.headers["set-cookie"].lower()
        with Session(env.engine) as s:  # type: ignore[arg-type]
            gone = s.exec(
                select(WebSession).where(WebSession.session_hash == hash_token(secret))
            ).first()
        assert gone is None
        assert SESSION_COOKIE not in c.cookies
        # The old cookie, replayed, is nobody: reads open on loopback, writes refused.
        c.cookies.set(SESSION_COOKIE, secret)
        assert c.get("/session").json()["authenticated"] is False
        body = {"scenario_id": 1, "tags": ["other"], "note": "after sign-out"}
        r = c.post("/annotations", json=body, headers={"Origin": SELF})
        assert "ended or expired" in assert_error(r, 401, "unauthorized")["message"]
        assert c.delete("/session", headers={"Origin": SELF}).status_code == 204  # twice: fine


def test_an_expired_session_is_nobody(env, tokens) -> None:
    with make_client() as c:
        assert _sign_in(c, tokens["experimenter"]).status_code == 200
        digest = hash_token(c.cookies[SESSION_COOKIE])
        with Session(env.engine) as s:  # type: ignore[arg-type]
            row = s.exec(select(WebSession).where(WebSession.session_hash == digest)).one()
            row.expires_at = datetime.now(UTC) - timedelta(seconds=1)
            s.add(row)
            s.commit()
        assert c.get("/session").json()["authenticated"] is False


def test_revoking_the_token_ends_its_sessions(env, tokens) -> None:
    from server.usecases.tokens import create_token

    with Session(env.engine) as s:  # type: ignore[arg-type]
        _, token = create_token(s, name="to-revoke-with-session", role="experimenter")
    with make_client() as c:
        assert _sign_in(c, token).status_code == 200
        assert c.get("/session").json()["authenticated"] is True
        r = c.delete("/tokens/to-revoke-with-session", headers=auth(tokens["admin"]))
        assert r.status_code == 200, r.text
        assert c.get("/session").json()["authenticated"] is False


def test_on_a_lan_address_every_read_needs_a_session_or_token(env, tokens) -> None:
    with make_client(host="0.0.0.0") as c:
        assert_error(c.get("/scenarios"), 401, "unauthorized")
        assert_error(c.get("/session"), 401, "unauthorized")
        assert c.get("/scenarios", headers=auth(tokens["viewer"])).status_code == 200
        assert _sign_in(c, tokens["viewer"]).status_code == 200
        assert c.get("/scenarios").status_code == 200
        assert c.get("/session").json()["reads_open"] is False
        assert c.delete("/session", headers={"Origin": SELF}).status_code == 204
        assert_error(c.get("/scenarios"), 401, "unauthorized")
