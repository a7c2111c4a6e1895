"""Server-side request timing shared by the benchmarks that time an ASGI app (not a benchmark:
`run_all.py` runs only `bench_*.py`)."""

from __future__ import annotations

import time
from typing import Any


class ServerTimer:
    """ASGI wrapper: the time from the request reaching the app to its last body byte sent,
    measured on the server's event loop (what the client's thread hops do not blur)."""

    def __init__(self, app: Any) -> None:
        self.app = app
        self.times_ms: list[float] = []

    async def __call__(self, scope: Any, receive: Any, send: Any) -> None:
        if scope["type"] != "http":
            await self.app(scope, receive, send)
            return
        t = time.perf_counter()

        async def timed_send(message: Any) -> None:
            await send(message)
            if message["type"] == "http.response.body" and not message.get("more_body"):
                self.times_ms.append((time.perf_counter() - t) * 1e3)

        await self.app(scope, receive, timed_send)
