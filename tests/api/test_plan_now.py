"""Plan now runs off the request thread: other requests go on while a plan runs, the same
plan asked again comes from the cache, a plan past the timeout answers 504, a full queue 429.

The planner is held on an event the test releases, so what is asserted is order (the plan
has not finished while the other requests answered), never a wall-clock duration; the
``wait_for`` guards only turn a hang into a failure.
"""

from __future__ import annotations

import asyncio
import threading
from collections.abc import Iterator
from typing import Any

import httpx
import pytest

from server.api.routes.planners import PLAN_CACHE_HEADER
from tests.api.conftest import Env, assert_error, auth

GUARD_S = 120.0  # a hang fails the test after this; nothing is timed
BASE = "http://t/api/v1"


class HeldPlanner:
    """Wraps StraightLinePlanner.plan: counts calls and holds each until released."""

    def __init__(self) -> None:
        self.calls = 0
        self.started = threading.Event()
        self.release = threading.Event()


@pytest.fixture
def held(monkeypatch: pytest.MonkeyPatch) -> Iterator[HeldPlanner]:
    from server.planners.straight_line import StraightLinePlanner

    state = HeldPlanner()
    original = StraightLinePlanner.plan

    def plan(self: Any, scenario: Any) -> Any:
        state.calls += 1
        state.started.set()
        assert state.release.wait(GUARD_S), "the test never released the planner"
        return original(self, scenario)

    monkeypatch.setattr(StraightLinePlanner, "plan", plan)
    yield state
    state.release.set()  # never leave a worker thread blocked


def _app(**settings: Any) -> Any:
    from server.api.config import ApiSettings
    from server.api.main import create_app

    return create_app(ApiSettings(run_jobs=False, **settings))


def _scenario_ids(env: Env) -> list[int]:
    from sqlmodel import Session, select

    from server.db.models import Scenario

    with Session(env.engine) as s:  # type: ignore[arg-type]
        return list(s.exec(select(Scenario.id).order_by(Scenario.id).limit(3)).all())


def _run(coro: Any) -> Any:
    return asyncio.run(asyncio.wait_for(coro, GUARD_S))


def test_other_requests_answer_while_a_plan_runs_and_a_repeat_is_cached(
    env: Env, tokens, held: HeldPlanner
) -> None:
    # One place for ordinary requests: a plan that held it would block every other request.
    app = _app(max_in_flight=1, plan_workers=1, plan_timeout_s=GUARD_S)
    sid = _scenario_ids(env)[0]
    headers = auth(tokens["experimenter"])
    body = {"scenario_id": sid}

    async def go() -> dict[str, Any]:
        transport = httpx.ASGITransport(app=app)
        async with httpx.AsyncClient(transport=transport, base_url=BASE, timeout=GUARD_S) as c:
            plan = asyncio.create_task(
                c.post("/planners/straight_line/plan", json=body, headers=headers)
            )
            assert await asyncio.to_thread(held.started.wait, GUARD_S)
            health = await c.get("http://t/healthz")
            listing = await c.get("/scenarios", params={"dataset": env.dataset})
            still_planning = not plan.done()
            held.release.set()
            first = await plan
            again = await c.post("/planners/straight_line/plan", json=body, headers=headers)
            return {
                "health": health,
                "listing": listing,
                "still_planning": still_planning,
                "first": first,
                "again": again,
            }

    out = _run(go())
    assert out["health"].status_code == 200
    assert out["listing"].status_code == 200 and out["listing"].json()["count"] > 0
    assert out["still_planning"], "the plan finished before the other requests answered"
    first, again = out["first"], out["again"]
    assert first.status_code == 200, first.text
    assert first.headers[PLAN_CACHE_HEADER] == "miss"
    assert again.status_code == 200 and again.headers[PLAN_CACHE_HEADER] == "hit"
    assert again.json() == first.json()
    assert held.calls == 1  # the second answer did not run the planner


def test_a_plan_past_the_timeout_is_504_and_its_result_is_kept(
    env: Env, tokens, held: HeldPlanner
) -> None:
    app = _app(plan_timeout_s=0.01)
    sid = _scenario_ids(env)[1]
    headers = auth(tokens["experimenter"])

    async def go() -> tuple[httpx.Response, httpx.Response]:
        transport = httpx.ASGITransport(app=app)
        async with httpx.AsyncClient(transport=transport, base_url=BASE, timeout=GUARD_S) as c:
            url = "/planners/straight_line/plan"
            # Held until released, so it cannot finish within any timeout.
            late = await c.post(url, json={"scenario_id": sid}, headers=headers)
            held.release.set()
            app.state.api_settings = app.state.api_settings.model_copy(
                update={"plan_timeout_s": GUARD_S}
            )
            again = await c.post(url, json={"scenario_id": sid}, headers=headers)
            return late, again

    late, again = _run(go())
    err = assert_error(late, 504, "plan_timeout")
    assert "SIDEWALK_PLAN_TIMEOUT_S" in err["message"] and "straight_line" in err["message"]
    assert err["detail"] == {"planner": "straight_line", "scenario_id": sid, "timeout_s": 0.01}
    # The timed-out run went on; the repeat shared it or found it cached: one planner call.
    assert again.status_code == 200, again.text
    assert held.calls == 1


def test_a_full_plan_queue_is_429_and_identical_requests_share_a_run(
    env: Env, tokens, held: HeldPlanner
) -> None:
    app = _app(plan_workers=1, plan_max_queued=0, plan_timeout_s=GUARD_S)
    a, b = _scenario_ids(env)[:2]
    headers = auth(tokens["experimenter"])
    url = "/planners/straight_line/plan"

    async def go() -> tuple[httpx.Response, httpx.Response, httpx.Response]:
        transport = httpx.ASGITransport(app=app)
        async with httpx.AsyncClient(transport=transport, base_url=BASE, timeout=GUARD_S) as c:
            first = asyncio.create_task(c.post(url, json={"scenario_id": a}, headers=headers))
            assert await asyncio.to_thread(held.started.wait, GUARD_S)
            same = asyncio.create_task(c.post(url, json={"scenario_id": a}, headers=headers))
            other = await c.post(url, json={"scenario_id": b}, headers=headers)
            held.release.set()
            return await first, await same, other

    first, same, other = _run(go())
    assert first.status_code == same.status_code == 200
    assert same.json() == first.json()
    assert "SIDEWALK_PLAN_MAX_QUEUED" in assert_error(other, 429, "too_many_requests")["message"]
    assert other.headers["retry-after"] == "30"
    assert held.calls == 1


def test_plan_errors_still_answer_through_the_queue(env: Env, tokens) -> None:
    app = _app()
    headers = auth(tokens["experimenter"])

    async def go() -> tuple[httpx.Response, httpx.Response]:
        transport = httpx.ASGITransport(app=app)
        async with httpx.AsyncClient(transport=transport, base_url=BASE, timeout=GUARD_S) as c:
            missing = await c.post(
                "/planners/straight_line/plan", json={"scenario_id": 999_999}, headers=headers
            )
            bad = await c.post(
                "/planners/move_base/plan",
                json={"scenario_id": 1, "parameters": {"no_such_parameter": 1}},
                headers=headers,
            )
            return missing, bad

    missing, bad = _run(go())
    assert "999999" in assert_error(missing, 404, "not_found")["message"]
    assert "no_such_parameter" in assert_error(bad, 422, "validation_error")["message"]
