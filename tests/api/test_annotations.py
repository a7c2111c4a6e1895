"""Annotations: reviewers' failure-reason tags on a scenario or a bag's time range."""

from __future__ import annotations

from sqlalchemy import inspect
from sqlmodel import Session, select

from server.db.models import Annotation, Bag, Scenario
from tests.api.conftest import assert_error, auth, make_client


def _ids(client) -> tuple[int, int, float]:  # noqa: ANN001
    s = client.get("/scenarios").json()["data"][0]
    bag = client.get(f"/bags/{s['bag_id']}").json()
    return s["id"], bag["id"], bag["duration_s"]


def test_create_list_edit_delete(client, tokens) -> None:
    sid, bid, duration = _ids(client)
    h = auth(tokens["experimenter"])
    r = client.post(
        "/annotations",
        json={"scenario_id": sid, "tags": ["cuts_corner"], "note": "clips it"},
        headers=h,
    )
    assert r.status_code == 201, r.text
    a = r.json()
    assert a["scenario_id"] == sid and a["bag_id"] is None and a["t_start"] is None
    assert a["tags"] == ["cuts_corner"] and a["note"] == "clips it"
    assert a["author"].startswith("experimenter-") and a["created_at"] and a["updated_at"]
    r = client.post(
        "/annotations",
        json={
            "bag_id": bid,
            "t_start": 1.0,
            "t_end": min(4.0, duration),
            "tags": ["freezes", "freezes"],
        },
        headers=auth(tokens["admin"]),
    )
    assert r.status_code == 201, r.text
    b = r.json()
    assert b["bag_id"] == bid and b["t_start"] == 1.0 and b["tags"] == ["freezes"]
    assert b["author"].startswith("admin-")

    assert client.get(f"/annotations/{a['id']}").json() == a
    everything = client.get("/annotations").json()
    assert everything["count"] == 2 and [x["id"] for x in everything["data"]] == [b["id"], a["id"]]
    assert client.get("/annotations", params={"scenario_id": sid}).json()["count"] == 1
    by_bag = client.get("/annotations", params={"bag_id": bid}).json()  # range + its scenarios
    assert by_bag["count"] == 2
    assert client.get("/annotations", params={"bag_id": bid + 999}).json()["count"] == 0
    tagged = client.get("/annotations", params={"tag": "freezes"}).json()
    assert [x["id"] for x in tagged["data"]] == [b["id"]]
    mine = client.get("/annotations", params={"author": a["author"]}).json()
    assert [x["id"] for x in mine["data"]] == [a["id"]]
    page = client.get("/annotations", params={"limit": 1, "offset": 1}).json()
    assert page["count"] == 2 and [x["id"] for x in page["data"]] == [a["id"]]
    assert_error(client.get("/annotations", params={"limit": 0}), 422, "validation_error")

    r = client.patch(
        f"/annotations/{a['id']}", json={"tags": ["hesitates", "wrong_side"]}, headers=h
    )
    assert r.status_code == 200, r.text
    assert r.json()["tags"] == ["hesitates", "wrong_side"] and r.json()["note"] == "clips it"
    assert r.json()["updated_at"] >= a["updated_at"]
    r = client.patch(f"/annotations/{a['id']}", json={"note": "on second look"}, headers=h)
    assert r.json()["note"] == "on second look" and r.json()["tags"] == ["hesitates", "wrong_side"]
    r = client.patch(f"/annotations/{a['id']}", json={"tags": ["invented"]}, headers=h)
    assert r.json()["tags"] == ["invented"]  # the default vocabulary has "other": open
    assert_error(
        client.patch("/annotations/999999", json={"note": "x"}, headers=h), 404, "not_found"
    )

    assert client.delete(f"/annotations/{a['id']}", headers=h).status_code == 204  # its author
    assert (
        client.delete(f"/annotations/{b['id']}", headers=auth(tokens["admin"])).status_code == 204
    )
    assert_error(client.get(f"/annotations/{a['id']}"), 404, "not_found")
    assert_error(client.delete(f"/annotations/{a['id']}", headers=h), 404, "not_found")
    assert client.get("/annotations").json() == {"data": [], "count": 0}


def test_unknown_tag_names_the_allowed_ones(env, tokens) -> None:
    closed = ["cuts_corner", "freezes"]
    with make_client(annotation_tags=closed) as c:
        sid, _, _ = _ids(c)
        body = {"scenario_id": sid, "tags": ["cuts_corner", "moonwalks"]}
        err = assert_error(
            c.post("/annotations", json=body, headers=auth(tokens["experimenter"])),
            422,
            "validation_error",
        )
        assert "moonwalks" in err["message"] and "cuts_corner, freezes" in err["message"]
        assert err["detail"] == {"unknown": ["moonwalks"], "allowed": closed}
        assert c.get("/annotations/tags").json() == {"tags": closed, "open": False}
        h = auth(tokens["experimenter"])
        a = c.post("/annotations", json={"scenario_id": sid, "tags": ["freezes"]}, headers=h).json()
        err = assert_error(
            c.patch(f"/annotations/{a['id']}", json={"tags": ["nope"]}, headers=h),
            422,
            "validation_error",
        )
        assert err["detail"]["unknown"] == ["nope"] and "cuts_corner" in err["message"]
        assert c.delete(f"/annotations/{a['id']}", headers=h).status_code == 204


def test_other_in_the_vocabulary_accepts_any_tag(env, tokens, monkeypatch) -> None:
    from server.api.config import ApiSettings
    from tests.conftest import _reset_caches

    monkeypatch.setenv("SIDEWALK_ANNOTATION_TAGS", "cuts_corner, other")
    _reset_caches()
    try:
        settings = ApiSettings.from_settings()
        assert settings.annotation_tags == ["cuts_corner", "other"]
        with make_client(**settings.model_dump()) as c:
            sid, _, _ = _ids(c)
            h = auth(tokens["experimenter"])
            r = c.post("/annotations", json={"scenario_id": sid, "tags": ["moonwalks"]}, headers=h)
            assert r.status_code == 201, r.text
            assert r.json()["tags"] == ["moonwalks"]
            assert c.get("/annotations/tags").json()["open"] is True
            assert c.delete(f"/annotations/{r.json()['id']}", headers=h).status_code == 204
    finally:
        monkeypatch.delenv("SIDEWALK_ANNOTATION_TAGS")
        _reset_caches()


def test_targets_and_ranges_are_validated(client, tokens) -> None:
    sid, bid, duration = _ids(client)
    h = auth(tokens["experimenter"])

    def post(body):  # noqa: ANN001, ANN202
        return client.post("/annotations", json={"tags": ["other"], **body}, headers=h)

    assert_error(
        post({"scenario_id": sid, "bag_id": bid, "t_start": 0, "t_end": 1}), 422, "validation_error"
    )
    assert_error(post({}), 422, "validation_error")
    err = assert_error(post({"bag_id": bid, "t_start": 3.0, "t_end": 2.0}), 422, "validation_error")
    assert err["detail"] == {"t_start": 3.0, "t_end": 2.0}
    assert_error(post({"bag_id": bid, "t_start": 1.0}), 422, "validation_error")
    assert_error(
        post({"bag_id": bid, "t_start": 0, "t_end": duration + 10}), 422, "validation_error"
    )
    assert_error(post({"scenario_id": sid, "t_start": 0, "t_end": 1}), 422, "validation_error")
    assert_error(post({"bag_id": bid, "t_start": -1, "t_end": 1}), 422, "validation_error")
    assert_error(post({"scenario_id": sid, "colour": "red"}), 422, "validation_error")
    assert_error(
        client.post("/annotations", json={"scenario_id": sid}, headers=h), 422, "validation_error"
    )
    assert_error(post({"scenario_id": 999999}), 404, "not_found")
    assert_error(post({"bag_id": 999999, "t_start": 0, "t_end": 1}), 404, "not_found")
    assert client.get("/annotations").json()["count"] == 0


def test_writes_need_an_experimenter(client, tokens) -> None:
    sid, _, _ = _ids(client)
    body = {"scenario_id": sid, "tags": ["other"]}
    r = client.post("/annotations", json=body)
    assert_error(r, 401, "unauthorized")
    assert r.headers["www-authenticate"] == "Bearer"
    err = assert_error(
        client.post("/annotations", json=body, headers=auth(tokens["viewer"])), 403, "forbidden"
    )
    assert err["detail"] == {"role": "viewer", "needed": "experimenter"}
    a = client.post("/annotations", json=body, headers=auth(tokens["experimenter"])).json()
    v = auth(tokens["viewer"])
    assert_error(client.patch(f"/annotations/{a['id']}", json={"note": "x"}), 401, "unauthorized")
    assert_error(
        client.patch(f"/annotations/{a['id']}", json={"note": "x"}, headers=v), 403, "forbidden"
    )
    assert_error(client.delete(f"/annotations/{a['id']}"), 401, "unauthorized")
    assert_error(client.delete(f"/annotations/{a['id']}", headers=v), 403, "forbidden")
    assert client.get(f"/annotations/{a['id']}", headers=v).status_code == 200  # reads: viewer
    with make_client(host="0.0.0.0") as c:  # reads follow the access guard
        assert_error(c.get("/annotations"), 401, "unauthorized")
        assert c.get("/annotations", headers=v).json()["count"] == 1
    assert (
        client.delete(f"/annotations/{a['id']}", headers=auth(tokens["admin"])).status_code == 204
    )


def test_deleting_a_bag_cascades(env, client, tokens) -> None:
    fks = inspect(env.engine).get_foreign_keys("annotation")
    assert {(f["referred_table"], f["options"].get("ondelete")) for f in fks} == {
        ("scenario", "CASCADE"),
        ("bag", "CASCADE"),
    }
    with Session(env.engine) as s:  # a throwaway copy of the bag and one scenario
        src = s.get(Bag, client.get("/bags").json()["data"][0]["id"])
        bag = Bag(**{**src.model_dump(exclude={"id"}), "sha256": "copy-for-cascade"})
        s.add(bag)
        s.commit()
        s.refresh(bag)
        sc = s.exec(select(Scenario).where(Scenario.bag_id == src.id)).first()
        copy = Scenario(**{**sc.model_dump(exclude={"id"}), "bag_id": bag.id})
        s.add(copy)
        s.commit()
        bag_id, scenario_id = bag.id, copy.id
    h = auth(tokens["experimenter"])
    for body in (
        {"scenario_id": scenario_id, "tags": ["other"]},
        {"bag_id": bag_id, "t_start": 0, "t_end": 1, "tags": ["other"]},
    ):
        assert client.post("/annotations", json=body, headers=h).status_code == 201
    with Session(env.engine) as s:
        s.delete(s.get(Bag, bag_id))
        s.commit()
        assert s.exec(select(Annotation)).all() == []


def test_only_the_author_or_an_admin_may_edit_or_delete(env, client, tokens) -> None:
    from server.usecases.tokens import create_token

    with Session(env.engine) as s:
        other = create_token(s, name=f"other-experimenter-{id(env)}", role="experimenter")[1]
    sid, _, _ = _ids(client)
    author, admin, viewer = (auth(tokens[r]) for r in ("experimenter", "admin", "viewer"))
    a = client.post(
        "/annotations", json={"scenario_id": sid, "tags": ["freezes"]}, headers=author
    ).json()
    url = f"/annotations/{a['id']}"

    for r in (
        client.patch(url, json={"note": "not mine"}, headers=auth(other)),
        client.delete(url, headers=auth(other)),
    ):
        err = assert_error(r, 403, "forbidden")
        assert a["author"] in err["message"]
        assert err["detail"] == {"author": a["author"], "token": f"other-experimenter-{id(env)}"}
    for r in (
        client.patch(url, json={"note": "x"}, headers=viewer),
        client.delete(url, headers=viewer),
    ):
        assert assert_error(r, 403, "forbidden")["detail"]["needed"] == "experimenter"
    assert client.get(url).json() == a  # nothing changed

    r = client.patch(url, json={"note": "mine"}, headers=author)
    assert r.status_code == 200 and r.json()["note"] == "mine" and r.json()["author"] == a["author"]
    r = client.patch(url, json={"tags": ["hesitates"]}, headers=admin)
    assert r.status_code == 200 and r.json()["tags"] == ["hesitates"]
    assert r.json()["author"] == a["author"]  # an admin's edit keeps the author
    assert_error(client.delete("/annotations/999999", headers=auth(other)), 404, "not_found")
    assert client.delete(url, headers=admin).status_code == 204
    assert_error(client.get(url), 404, "not_found")

    b = client.post(
        "/annotations", json={"scenario_id": sid, "note": "to delete"}, headers=author
    ).json()
    assert client.delete(f"/annotations/{b['id']}", headers=author).status_code == 204
