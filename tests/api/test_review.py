"""The failure queue (/review/queue), its seeded samples (/review/sample) and /session."""

from __future__ import annotations

import csv
import io
import math
from collections import Counter
from typing import Any

import pytest
from sqlmodel import Session, col, select

from server.db.models import PlannerConfig, Scenario, Score
from tests.api.conftest import Env, assert_error, auth


def _queue(client, **params: Any) -> dict[str, Any]:  # noqa: ANN001
    r = client.get("/review/queue", params={"dataset": "sim", "limit": 500, **params})
    assert r.status_code == 200, r.text
    return r.json()


def _scores(env: Env, planner: str) -> dict[int, float]:
    """scenario id -> Hausdorff of ``planner``'s (only) configuration, read from the database."""
    with Session(env.engine) as s:  # type: ignore[arg-type]
        rows = s.exec(
            select(Score.scenario_id, Score.hausdorff)
            .join(PlannerConfig)
            .where(PlannerConfig.planner == planner)
        ).all()
    return {int(sid): float(h) for sid, h in rows}


@pytest.fixture(scope="module")
def annotated(env: Env, client, tokens) -> dict[str, set[int]]:  # noqa: ANN001
    """One scenario annotated directly (cuts_corner), and a bag range (freezes) covering the
    next two scenarios of that bag; the scenario ids each tag covers."""
    with Session(env.engine) as s:  # type: ignore[arg-type]
        rows = s.exec(select(Scenario).order_by(col(Scenario.bag_id), col(Scenario.k))).all()
    first, second, third = rows[0], rows[1], rows[2]
    h = auth(tokens["experimenter"])
    r = client.post(
        "/annotations", json={"scenario_id": first.id, "tags": ["cuts_corner"]}, headers=h
    )
    assert r.status_code == 201, r.text
    body = {"bag_id": second.bag_id, "t_start": second.t_s, "t_end": third.t_s, "tags": ["freezes"]}
    assert client.post("/annotations", json=body, headers=h).status_code == 201
    return {"cuts_corner": {first.id}, "freezes": {second.id, third.id}}  # type: ignore[arg-type]


def test_worst_first_by_default_and_every_scored_scenario(client, env) -> None:
    q = _queue(client, planner="move_base")
    scores = _scores(env, "move_base")
    assert q["sort"] == "worst" and q["planner"] == "move_base"
    assert q["count"] == len(q["data"]) == len(scores) > 3
    got = [math.inf if i["hausdorff"] is None else i["hausdorff"] for i in q["data"]]
    assert got == sorted(got, reverse=True)
    for item in q["data"]:
        h = scores[item["id"]]
        assert item["hausdorff"] == (h if math.isfinite(h) else None)
        assert item["compliant"] == (h <= q["eps"])
        assert item["synthetic"] is True and item["dataset"] == "sim"
    best = _queue(client, planner="move_base", sort="best")["data"]
    assert [i["id"] for i in best][0] == min(scores, key=lambda k: (scores[k], k))


def test_without_a_planner_the_queue_is_in_bag_order(client) -> None:
    q = _queue(client)
    assert q["sort"] == "time" and q["planner"] is None
    keys = [(i["bag_id"], i["t"]) for i in q["data"]]
    assert keys == sorted(keys)
    assert all(i["hausdorff"] is None and i["compliant"] is None for i in q["data"])
    assert q["count"] == client.get("/scenarios", params={"dataset": "sim"}).json()["count"]


def test_pages_are_stable_and_cover_the_queue_once(client) -> None:
    full = [i["id"] for i in _queue(client, planner="move_base")["data"]]
    pages = [
        _queue(client, planner="move_base", limit=3, offset=o)["data"]
        for o in range(0, len(full), 3)
    ]
    assert [i["id"] for p in pages for i in p] == full


def test_score_filters(client, env) -> None:
    scores = _scores(env, "move_base")
    q = _queue(client, planner="move_base")
    eps, dev = q["eps"], q["deviation"]
    cases = {
        "compliant": lambda h: h <= eps,
        "not_compliant": lambda h: h > eps,
        "deviation": lambda h: h > dev,
    }
    for outcome, rule in cases.items():
        ids = {i["id"] for i in _queue(client, planner="move_base", outcome=outcome)["data"]}
        assert ids == {k for k, h in scores.items() if rule(h)}, outcome
        assert ids or outcome == "deviation"  # no generated plan here deviates by 3 m
    lo, hi = sorted(scores.values())[1], sorted(scores.values())[-2]
    ids = {
        i["id"]
        for i in _queue(client, planner="move_base", hausdorff_min=lo, hausdorff_max=hi)["data"]
    }
    assert ids == {k for k, h in scores.items() if lo <= h <= hi}
    assert _queue(client, planner="move_base", robot="spot")["count"] == 0
    assert _queue(client, planner="move_base", robot="jackal")["count"] == len(scores)


def test_a_failed_plan_is_worst_and_a_deviation(client, env) -> None:
    """A failed plan scores Hausdorff inf: first in the queue, a deviation, shown as null."""
    scores = _scores(env, "move_base")
    victim = min(scores, key=lambda k: (scores[k], k))  # the best one, to make it the worst
    with Session(env.engine) as s:
        row = s.exec(
            select(Score)
            .join(PlannerConfig)
            .where(PlannerConfig.planner == "move_base", Score.scenario_id == victim)
        ).one()
        before, row.hausdorff, row.status = (row.hausdorff, row.status), math.inf, "failed"
        s.add(row)
        s.commit()
        try:
            first = _queue(client, planner="move_base")["data"][0]
            assert first["id"] == victim and first["hausdorff"] is None
            assert first["status"] == "failed" and first["compliant"] is False
            dev = _queue(client, planner="move_base", outcome="deviation")["data"]
            assert [i["id"] for i in dev] == [victim]
            capped = _queue(client, planner="move_base", hausdorff_max=100.0)
            assert victim not in {i["id"] for i in capped["data"]}
        finally:
            row.hausdorff, row.status = before
            s.add(row)
            s.commit()


def test_label_filter(client) -> None:
    everything = _queue(client)["data"]
    labels = Counter(lab for i in everything for lab in i["labels"])
    assert labels, "the generated bag has tags or situations"
    lab = sorted(labels)[0]
    got = _queue(client, label=lab)["data"]
    assert {i["id"] for i in got} == {i["id"] for i in everything if lab in i["labels"]}


def test_planner_disagreement(client, env) -> None:
    mb, sl = _scores(env, "move_base"), _scores(env, "straight_line")
    q = _queue(client, planner="move_base", hausdorff_min=0.5, vs_planner="straight_line",
               vs_hausdorff_max=1.0)  # fmt: skip
    want = {k for k in mb if mb[k] >= 0.5 and sl[k] <= 1.0}
    assert 0 < len(want) < len(mb)
    assert {i["id"] for i in q["data"]} == want
    assert q["vs_planner"] == "straight_line" and q["vs_planner_config_id"] is not None
    for i in q["data"]:
        assert i["vs_hausdorff"] == pytest.approx(sl[i["id"]])


def test_annotation_filters(client, annotated) -> None:
    everything = {i["id"] for i in _queue(client)["data"]}
    yes = _queue(client, annotated=True)
    assert {i["id"] for i in yes["data"]} == annotated["cuts_corner"] | annotated["freezes"]
    no = {i["id"] for i in _queue(client, annotated=False)["data"]}
    assert no == everything - annotated["cuts_corner"] - annotated["freezes"]
    for tag, ids in annotated.items():
        got = _queue(client, annotation_tag=tag)["data"]
        assert {i["id"] for i in got} == ids, tag
        assert all(i["annotation_tags"] == [tag] and i["n_annotations"] == 1 for i in got)
    assert _queue(client, annotation_tag="never_given")["count"] == 0


def test_sample_is_seeded_and_tallies_the_tags(client, annotated) -> None:
    params = {"dataset": "sim", "planner": "move_base", "n": 5}
    a = client.get("/review/sample", params={**params, "seed": 1}).json()
    again = client.get("/review/sample", params={**params, "seed": 1}).json()
    other = client.get("/review/sample", params={**params, "seed": 2}).json()
    ids = [i["id"] for i in a["data"]]
    assert ids == [i["id"] for i in again["data"]]
    assert ids != [i["id"] for i in other["data"]]
    assert a["n"] == len(set(ids)) == 5 and a["synthetic"] is True
    population = {i["id"] for i in _queue(client, planner="move_base")["data"]}
    assert a["population"] == len(population) and set(ids) <= population
    want = Counter(t for i in a["data"] for t in (i["annotation_tags"] or ["(not annotated)"]))
    assert {r["tag"]: r["n"] for r in a["tally"]} == dict(want)
    assert a["n_annotated"] == sum(1 for i in a["data"] if i["n_annotations"])
    whole = client.get("/review/sample", params={**params, "n": 1000, "seed": 3}).json()
    assert whole["n"] == whole["population"] == len(population)
    tally = {r["tag"]: r["n"] for r in whole["tally"]}
    assert tally["cuts_corner"] == 1 and tally["freezes"] == 2


def test_tally_csv(client, annotated) -> None:
    params = {"dataset": "sim", "planner": "move_base", "n": 1000, "seed": 3}
    r = client.get("/review/sample/tally.csv", params=params)
    assert r.status_code == 200 and r.headers["content-type"].startswith("text/csv")
    assert "attachment" in r.headers["content-disposition"]
    rows = list(csv.DictReader(io.StringIO(r.text)))
    sample = client.get("/review/sample", params=params).json()
    assert [(x["tag"], int(x["n_scenarios"])) for x in rows] == [
        (t["tag"], t["n"]) for t in sample["tally"]
    ]
    assert {x["synthetic"] for x in rows} == {"True"} and {x["planner"] for x in rows} == {
        "move_base"
    }


@pytest.mark.parametrize(
    ("params", "status", "where"),
    [
        ({"outcome": "deviation"}, 422, "planner"),
        ({"hausdorff_min": 1.0}, 422, "planner"),
        ({"vs_hausdorff_max": 1.0}, 422, "vs_planner"),
        ({"planner": "move_base", "hausdorff_min": 3, "hausdorff_max": 1}, 422, "hausdorff_min"),
        ({"sort": "worst"}, 422, "sort"),
        ({"outcome": "bad"}, 422, "outcome"),
    ],
)
def test_bad_queue_requests_name_the_field(client, params, status, where) -> None:
    err = assert_error(client.get("/review/queue", params=params), status, "validation_error")
    assert where in str(err["detail"]) or where in err["message"]


def test_unknown_dataset_and_configuration(client, env) -> None:
    assert_error(client.get("/review/queue", params={"dataset": "nope"}), 404, "not_found")
    r = client.get("/review/queue", params={"planner_config_id": 999_999})
    assert_error(r, 404, "not_found")
    with Session(env.engine) as s:
        sl = s.exec(select(PlannerConfig).where(PlannerConfig.planner == "straight_line")).one()
    r = client.get("/review/queue", params={"planner": "move_base", "planner_config_id": sl.id})
    assert "straight_line" in assert_error(r, 422, "validation_error")["message"]
    by_id = _queue(client, planner_config_id=sl.id)
    assert by_id["planner"] == "straight_line" and by_id["count"] == len(
        _scores(env, "straight_line")
    )
    assert _queue(client, planner="not_scored")["count"] == 0


def test_session_reports_the_role(client, tokens) -> None:
    anon = client.get("/session").json()
    assert anon == {
        "authenticated": False, "name": None, "role": None, "reads_open": True,
        "can_annotate": False, "can_plan": False, "can_run_jobs": False, "auth": "none",
    }  # fmt: skip
    viewer = client.get("/session", headers=auth(tokens["viewer"])).json()
    assert viewer["role"] == "viewer" and viewer["authenticated"] and not viewer["can_annotate"]
    exp = client.get("/session", headers=auth(tokens["experimenter"])).json()
    assert exp["can_annotate"] and exp["can_plan"] and not exp["can_run_jobs"]
    admin = client.get("/session", headers=auth(tokens["admin"])).json()
    assert admin["can_run_jobs"] and admin["auth"] == "bearer"
    assert_error(client.get("/session", headers=auth("not-a-token")), 401, "unauthorized")
