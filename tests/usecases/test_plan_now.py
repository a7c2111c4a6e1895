"""The plan cache is a bounded LRU; bad queue sizes are refused naming them."""

from __future__ import annotations

import pytest

from server.usecases.errors import InvalidInput
from server.usecases.plan_now import PlanCache, PlanQueueConfig


def test_the_cache_keeps_the_most_recently_used() -> None:
    cache = PlanCache(2)
    cache.put("a", {"n": 1})
    cache.put("b", {"n": 2})
    assert cache.get("a") == {"n": 1}  # "a" is now the most recent
    cache.put("c", {"n": 3})
    assert cache.get("b") is None and cache.get("a") == {"n": 1} and cache.get("c") == {"n": 3}
    assert len(cache) == 2


def test_a_zero_size_cache_keeps_nothing() -> None:
    cache = PlanCache(0)
    cache.put("a", {"n": 1})
    assert cache.get("a") is None and len(cache) == 0


@pytest.mark.parametrize(
    ("kwargs", "named"),
    [
        ({"workers": 0}, "workers"),
        ({"max_queued": -1}, "max_queued"),
        ({"cache_size": -1}, "cache"),
    ],
)
def test_bad_queue_sizes_are_refused(kwargs: dict[str, int], named: str) -> None:
    with pytest.raises(InvalidInput, match=named):
        PlanQueueConfig(**kwargs)
