"""A burst of concurrent requests is served, not stalled on the database pool."""

from __future__ import annotations

import asyncio

import httpx

from tests.api.conftest import Env, auth


def test_a_burst_of_120_concurrent_requests_all_succeed(env: Env, tokens) -> None:
    from server.api.config import ApiSettings
    from server.api.main import create_app

    app = create_app(ApiSettings(run_jobs=False))
    headers = auth(tokens["experimenter"])

    async def burst() -> list[int]:
        transport = httpx.ASGITransport(app=app)
        base = "http://t/api/v1"
        async with httpx.AsyncClient(transport=transport, base_url=base, timeout=120) as c:

            async def one(i: int) -> int:
                if i % 3:
                    r = await c.get("/scenarios", params={"dataset": env.dataset}, headers=headers)
                else:
                    body = {"scenario_id": 1, "tags": ["other"], "note": f"burst {i}"}
                    r = await c.post("/annotations", json=body, headers=headers)
                return r.status_code

            return await asyncio.gather(*(one(i) for i in range(120)))

    codes = asyncio.run(burst())
    assert sorted(set(codes)) == [200, 201], codes
    from sqlmodel import Session, col, func, select

    from server.db.models import Annotation

    with Session(env.engine) as s:  # type: ignore[arg-type]
        n = s.exec(
            select(func.count(col(Annotation.id))).where(col(Annotation.note).like("burst %"))
        ).one()
    assert n == codes.count(201) == 40
