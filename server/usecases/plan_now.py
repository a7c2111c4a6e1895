"""Plan now, off the request thread: a bounded worker pool and a result cache.

``POST /planners/{name}/plan`` hands its plan to a :class:`PlanQueue`: ``workers`` threads
run plans, at most ``max_queued`` more wait, and a request beyond that is refused (``Busy``)
instead of piling up. Results are kept in an LRU keyed by (scenario, planner configuration,
ε), so asking again for the same plan answers from memory, and identical requests while one
runs share that run.

Threads rather than processes: a worker reuses the process's JIT-compiled navfn and loaded
networks (a fresh process pays numba compilation and the torch import, seconds, per worker),
and the heavy parts (numba, numpy, torch) release the GIL. A thread cannot be killed, so a
plan past its caller's timeout runs on and fills the cache; it keeps its worker meanwhile,
which the bound on queued plans accounts for.
"""

from __future__ import annotations

import threading
from collections import OrderedDict
from collections.abc import Callable, Hashable, Mapping
from concurrent.futures import Future, ThreadPoolExecutor
from dataclasses import dataclass
from typing import Any

from sqlalchemy.engine import Engine

from server.usecases.errors import Busy, InvalidInput
from server.usecases.planning import prepare_plan, run_plan


@dataclass(frozen=True)
class PlanQueueConfig:
    workers: int = 2  # threads running plans
    max_queued: int = 8  # plans waiting for a worker beyond those running; more: Busy
    cache_size: int = 256  # plan results kept (LRU); 0 keeps none

    def __post_init__(self) -> None:
        if self.workers < 1:
            raise InvalidInput(f"plan workers must be >= 1 (got {self.workers})")
        if self.max_queued < 0 or self.cache_size < 0:
            raise InvalidInput(
                f"plan max_queued and cache_size must be >= 0 "
                f"(got {self.max_queued}, {self.cache_size})"
            )


@dataclass(frozen=True)
class PlanOutcome:
    """A plan's JSON (``plan_scenario``'s contract) and whether it came from the cache."""

    plan: dict[str, Any]
    cached: bool


class PlanCache:
    """A bounded, thread-safe LRU of plan results."""

    def __init__(self, size: int) -> None:
        self.size = size
        self._items: OrderedDict[Hashable, dict[str, Any]] = OrderedDict()
        self._lock = threading.Lock()

    def get(self, key: Hashable) -> dict[str, Any] | None:
        with self._lock:
            found = self._items.get(key)
            if found is not None:
                self._items.move_to_end(key)
            return found

    def put(self, key: Hashable, value: dict[str, Any]) -> None:
        if self.size == 0:
            return
        with self._lock:
            self._items[key] = value
            self._items.move_to_end(key)
            while len(self._items) > self.size:
                self._items.popitem(last=False)

    def __len__(self) -> int:
        with self._lock:
            return len(self._items)


def _request_key(name: str, scenario_id: int, params: Mapping[str, Any], eps_m: float) -> str:
    import json

    return json.dumps([name, scenario_id, params, eps_m], sort_keys=True, default=str)


class PlanQueue:
    """Runs "plan now" requests on a bounded pool; ``submit`` returns a ``Future``."""

    def __init__(self, config: PlanQueueConfig) -> None:
        self.config = config
        self.cache = PlanCache(config.cache_size)
        self._lock = threading.Lock()
        self._admitted = 0  # plans running or waiting
        self._running: dict[str, Future[PlanOutcome]] = {}  # by request, to share a run
        self._pool: ThreadPoolExecutor | None = None

    def _executor(self) -> ThreadPoolExecutor:
        if self._pool is None:  # started on first use: most servers never plan on demand
            self._pool = ThreadPoolExecutor(self.config.workers, thread_name_prefix="plan-now")
        return self._pool

    def submit(
        self,
        engine: Engine,
        name: str,
        scenario_id: int,
        params: Mapping[str, Any] | None = None,
        *,
        eps_m: float | None = None,
    ) -> Future[PlanOutcome]:
        """Queue one plan (``Busy`` when ``workers + max_queued`` are taken). The future's
        result is a :class:`PlanOutcome`, its exception what ``plan_scenario`` raises."""
        from server.settings import get_settings

        eps = get_settings().eps_m if eps_m is None else eps_m
        params = dict(params or {})
        request = _request_key(name, scenario_id, params, eps)
        limit = self.config.workers + self.config.max_queued
        with self._lock:
            shared = self._running.get(request)
            if shared is not None:
                return shared
            if self._admitted >= limit:
                raise Busy(
                    f"{self._admitted} plans are running or waiting (the most is {limit}: "
                    "SIDEWALK_PLAN_WORKERS + SIDEWALK_PLAN_MAX_QUEUED); try again shortly"
                )
            self._admitted += 1
            future = self._executor().submit(self._run, engine, name, scenario_id, params, eps)
            self._running[request] = future
        future.add_done_callback(self._finished(request))
        return future

    def _finished(self, request: str) -> Callable[[Future[PlanOutcome]], None]:
        def done(_future: Future[PlanOutcome]) -> None:
            with self._lock:
                self._admitted -= 1
                self._running.pop(request, None)

        return done

    def _run(
        self, engine: Engine, name: str, scenario_id: int, params: dict[str, Any], eps_m: float
    ) -> PlanOutcome:
        prepared = prepare_plan(engine, name, scenario_id, params)
        key = (*prepared.key, eps_m)
        hit = self.cache.get(key)
        if hit is not None:
            return PlanOutcome(hit, cached=True)
        plan = run_plan(prepared, eps_m=eps_m)
        self.cache.put(key, plan)
        return PlanOutcome(plan, cached=False)

    def close(self) -> None:
        """Stop taking plans; those running finish in their threads (not waited for)."""
        if self._pool is not None:
            self._pool.shutdown(wait=False, cancel_futures=True)
            self._pool = None
