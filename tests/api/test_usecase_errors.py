"""A use case's refusal becomes one HTTP status, in the one error format (server.api.errors)."""

from __future__ import annotations

import pytest
from fastapi import FastAPI
from fastapi.testclient import TestClient

from server.api import errors
from server.jobs.store import JobError, JobStateError, QueueFullError
from server.usecases import errors as usecase
from tests.api.conftest import assert_error

CASES = [
    (usecase.NotFound("no scenario with id 7"), 404, "not_found", None),
    (usecase.InvalidInput("spacing_m must be > 0"), 422, "validation_error", None),
    (usecase.Conflict("a token named 'x' already exists"), 409, "conflict", None),
    (usecase.Forbidden("outside", code="outside_data_roots"), 403, "outside_data_roots", None),
    (usecase.Busy("queue full"), 429, "too_many_requests", "30"),
    (usecase.Unavailable("database down"), 503, "unavailable", "30"),
    (JobError("planners is empty"), 422, "validation_error", None),
    (QueueFullError("100 jobs are already queued"), 429, "too_many_requests", "30"),
    (JobStateError("job 3 is already done"), 409, "conflict", None),
]


@pytest.mark.parametrize(
    ("exc", "status", "code", "retry_after"), CASES, ids=[type(c[0]).__name__ for c in CASES]
)
def test_each_error_class_has_its_status(exc, status, code, retry_after) -> None:
    app = FastAPI()
    errors.install(app)

    detail = [{"loc": ["query", "x"], "msg": "why"}]

    @app.get("/boom")
    def boom() -> None:
        raise type(exc)(exc.message, code=exc.code, detail=detail)

    r = TestClient(app).get("/boom")
    err = assert_error(r, status, code)
    assert err["message"] == exc.message
    assert err["detail"] == detail
    assert r.headers.get("Retry-After") == retry_after
