"""Batch jobs over the API: 202, progress, results, events, cancel, queue limit, roles."""

from __future__ import annotations

import json
from collections.abc import Iterator

import pytest
from fastapi.testclient import TestClient
from sqlmodel import Session, col, func, select

from server.db.models import Job, Score
from tests.api.conftest import Env, assert_error, auth, make_client, wait_for


@pytest.fixture
def jclient(env: Env) -> Iterator[TestClient]:
    """An app whose job runner runs in-process (one worker), as ``sidewalk serve`` does."""
    with make_client(run_jobs=True, jobs_workers=1, jobs_stale_s=3.0) as c:
        yield c


def n_scores(env: Env, pc_id: int) -> tuple[int, int]:
    """(rows, distinct scenarios) stored for a planner config."""
    with Session(env.engine) as s:  # type: ignore[arg-type]
        q = select(func.count(col(Score.id)), func.count(func.distinct(Score.scenario_id)))
        return tuple(s.exec(q.where(Score.planner_config_id == pc_id)).one())  # type: ignore[return-value]


def test_job_runs_to_done_with_progress_results_and_events(jclient, env, tokens) -> None:
    body = {
        "dataset": env.dataset,
        "planners": [{"name": "straight_line", "params": {"spacing_m": 0.1}}],
    }
    r = jclient.post("/jobs", json=body, headers=auth(tokens["admin"]))
    assert r.status_code == 202, r.text
    job = r.json()
    assert job["kind"] == "evaluate" and job["status"] in ("queued", "running")
    assert job["created_by"].startswith("admin-") and job["synthetic"] is True
    n_scen = jclient.get("/scenarios", params={"dataset": env.dataset, "limit": 1}).json()["count"]
    assert job["n_total"] == n_scen

    done = wait_for(jclient, job["id"], {"done", "failed"})
    assert done["status"] == "done", done
    assert done["n_done"] == done["n_total"] == n_scen
    assert done["fraction"] == 1.0 and done["eta_s"] == 0.0 and done["rate_per_s"] > 0
    [pc] = done["result"]["planner_configs"]
    assert n_scores(env, pc["planner_config_id"]) == (n_scen, n_scen)

    res = jclient.get(f"/jobs/{job['id']}/results").json()
    [row] = res["data"]
    assert row["planner_config_id"] == pc["planner_config_id"] and row["total"]["n"] == n_scen
    assert res["synthetic"] is True

    with jclient.stream("GET", f"/jobs/{job['id']}/events") as stream:
        assert stream.headers["content-type"].startswith("text/event-stream")
        text = "".join(stream.iter_text())
    events = [b for b in text.split("\n\n") if b.strip()]
    assert events[0].startswith("event: progress") and events[-1].startswith("event: end")
    last = json.loads(events[-1].split("data: ", 1)[1])
    assert last["status"] == "done" and last["n_done"] == n_scen

    # The same job again: nothing left to score, nothing stored twice.
    again = jclient.post("/jobs", json=body, headers=auth(tokens["admin"])).json()
    assert again["n_done"] == again["n_total"]
    assert wait_for(jclient, again["id"], {"done"})["n_done"] == n_scen
    assert n_scores(env, pc["planner_config_id"]) == (n_scen, n_scen)

    listed = jclient.get("/jobs", params={"status": "done", "kind": "evaluate"}).json()
    assert {job["id"], again["id"]} <= {j["id"] for j in listed["data"]}


def test_cancel_queued_and_ended_jobs(env, tokens) -> None:
    # No runner: a posted job stays queued, so cancel is immediate and deterministic.
    with make_client(run_jobs=False) as c:
        body = {
            "dataset": env.dataset,
            "planners": [{"name": "straight_line", "params": {"spacing_m": 0.2}}],
        }
        job = c.post("/jobs", json=body, headers=auth(tokens["admin"])).json()
        assert job["status"] == "queued"
        r = c.post(f"/jobs/{job['id']}/cancel", headers=auth(tokens["admin"]))
        assert r.status_code == 202 and r.json()["status"] == "cancelled"
        assert_error(
            c.post(f"/jobs/{job['id']}/cancel", headers=auth(tokens["admin"])), 409, "conflict"
        )
        assert_error(c.post("/jobs/99999/cancel", headers=auth(tokens["admin"])), 404, "not_found")
        assert_error(c.get(f"/jobs/{job['id']}/results"), 404, "not_found")


def test_queue_limit_is_a_429(env, tokens) -> None:
    with make_client(run_jobs=False, jobs_max_queued=1) as c:
        with Session(env.engine) as s:  # type: ignore[arg-type]
            queued = s.exec(select(func.count(col(Job.id))).where(Job.status == "queued")).one()
        assert queued == 0
        body = {
            "dataset": env.dataset,
            "planners": [{"name": "straight_line", "params": {"spacing_m": 0.3}}],
        }
        first = c.post("/jobs", json=body, headers=auth(tokens["admin"]))
        assert first.status_code == 202
        second = c.post("/jobs", json=body, headers=auth(tokens["admin"]))
        err = assert_error(second, 429, "too_many_requests")
        assert "SIDEWALK_JOBS_MAX_QUEUED" in err["message"] and second.headers["retry-after"]
        c.post(f"/jobs/{first.json()['id']}/cancel", headers=auth(tokens["admin"]))


@pytest.mark.parametrize(
    ("body", "where"),
    [
        ({"dataset": "nope", "planners": [{"name": "move_base"}]}, "no dataset named 'nope'"),
        ({"dataset": "sim", "planners": [{"name": "warp_drive"}]}, "unknown planner 'warp_drive'"),
        ({"dataset": "sim", "planners": []}, "planners"),
        (
            {"dataset": "sim", "planners": [{"name": "move_base", "params": {"no_such": 1}}]},
            "no_such",
        ),
        ({"dataset": "sim", "planners": [{"name": "move_base"}], "extra": 1}, "extra"),
        (
            {"dataset": "sim", "planners": [{"name": "move_base"}, {"name": "move_base"}]},
            "same name and parameters",
        ),
    ],
)
def test_bad_job_requests_are_422_naming_the_field(client, tokens, body, where) -> None:
    err = assert_error(
        client.post("/jobs", json=body, headers=auth(tokens["admin"])), 422, "validation_error"
    )
    assert where in err["message"] or where in json.dumps(err["detail"])


def test_unknown_job_and_status(client) -> None:
    assert_error(client.get("/jobs/123456"), 404, "not_found")
    assert_error(client.get("/jobs/123456/events"), 404, "not_found")
    err = assert_error(client.get("/jobs", params={"status": "sleeping"}), 422, "validation_error")
    assert "queued" in err["message"]
