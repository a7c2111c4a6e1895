"""One error format for every error: ``{"error": {"code", "message", "detail"}}``."""

from __future__ import annotations

import logging
import re
from collections.abc import Mapping
from typing import Any

from fastapi import FastAPI, Request
from fastapi.encoders import jsonable_encoder
from fastapi.exceptions import RequestValidationError
from fastapi.responses import JSONResponse
from starlette.exceptions import HTTPException as StarletteHTTPException

from server.usecases import errors as usecase

log = logging.getLogger("sidewalk.api")

CODES = {
    400: "bad_request",
    401: "unauthorized",
    403: "forbidden",
    404: "not_found",
    405: "method_not_allowed",
    409: "conflict",
    413: "payload_too_large",
    422: "validation_error",
    429: "too_many_requests",
    500: "internal_error",
    503: "unavailable",
    504: "timeout",
}


class ApiError(StarletteHTTPException):
    """An HTTP error with an explicit code and detail, raised by handlers and dependencies
    (use cases raise ``server.usecases.errors`` instead, mapped by ``STATUS``)."""

    def __init__(
        self,
        status_code: int,
        message: str,
        *,
        code: str | None = None,
        detail: Any = None,
        headers: dict[str, str] | None = None,
    ) -> None:
        super().__init__(status_code, message, headers)
        self.code = code or CODES.get(status_code, "error")
        self.message = message
        self.extra = detail


# The one place a use case's refusal becomes an HTTP status (the CLI's exit codes: server.cli).
STATUS: dict[type[usecase.UseCaseError], int] = {
    usecase.NotFound: 404,
    usecase.InvalidInput: 422,
    usecase.Conflict: 409,
    usecase.Forbidden: 403,
    usecase.Busy: 429,
    usecase.Unavailable: 503,
}
RETRY_AFTER_S = {429: 30, 503: 30}  # seconds a client should wait before trying again


def status_of(exc: usecase.UseCaseError) -> int:
    """The HTTP status of a use-case error (its nearest class in ``STATUS``)."""
    for cls in type(exc).__mro__:
        if cls in STATUS:
            return STATUS[cls]
    return 400


def not_found(message: str) -> ApiError:
    return ApiError(404, message)


def invalid(message: str, detail: Any = None) -> ApiError:
    return ApiError(422, message, detail=detail)


def error_body(code: str, message: str, detail: Any = None) -> dict[str, Any]:
    return {"error": {"code": code, "message": message, "detail": jsonable_encoder(detail)}}


def error_response(
    status_code: int,
    message: str,
    *,
    code: str | None = None,
    detail: Any = None,
    headers: Mapping[str, str] | None = None,
) -> JSONResponse:
    return JSONResponse(
        error_body(code or CODES.get(status_code, "error"), message, detail),
        status_code=status_code,
        headers=headers,
    )


_METHODS = ("GET", "HEAD", "POST", "PUT", "PATCH", "DELETE", "OPTIONS")


def _template(path: str) -> re.Pattern[str]:
    """A regex of an OpenAPI path: each ``{param}`` is one path segment."""
    return re.compile("[^/]+".join(re.escape(part) for part in re.split(r"\{[^/{}]+\}", path)))


def allowed_methods(request: Request) -> list[str]:
    """The methods the OpenAPI schema gives the request's path (empty for a path outside it).

    Starlette's 405 lists only the methods of the first route whose path matched, but FastAPI
    makes one route per method (GET and POST /annotations are two), so that ``Allow`` misses
    methods; RFC 9110 wants all of them. A literal path (/annotations/tags) is its own
    resource even though a templated one (/annotations/{id}) matches it too.
    """
    paths: dict[str, dict[str, Any]] = request.app.openapi().get("paths", {})
    path, root = request.scope.get("path", ""), request.scope.get("root_path", "")
    if root and path.startswith(root):
        path = path[len(root) :]
    if path in paths:
        items = [paths[path]]
    else:
        items = [v for k, v in paths.items() if "{" in k and _template(k).fullmatch(path)]
    found = {m.upper() for item in items for m in item}
    return [m for m in _METHODS if m in found]


async def _http_error(request: Request, exc: Exception) -> JSONResponse:
    assert isinstance(exc, StarletteHTTPException)
    if isinstance(exc, ApiError):
        return error_response(
            exc.status_code, exc.message, code=exc.code, detail=exc.extra, headers=exc.headers
        )
    message = exc.detail if isinstance(exc.detail, str) else CODES.get(exc.status_code, "error")
    detail = None if isinstance(exc.detail, str) else exc.detail
    headers = exc.headers
    if exc.status_code == 405 and (methods := allowed_methods(request)):
        headers = {**(headers or {}), "Allow": ", ".join(methods)}
    return error_response(exc.status_code, message, detail=detail, headers=headers)


async def _usecase_error(_request: Request, exc: Exception) -> JSONResponse:
    assert isinstance(exc, usecase.UseCaseError)
    status = status_of(exc)
    retry = RETRY_AFTER_S.get(status)
    return error_response(
        status,
        exc.message,
        code=exc.code,
        detail=exc.detail,
        headers={"Retry-After": str(retry)} if retry else None,
    )


async def _validation_error(_request: Request, exc: Exception) -> JSONResponse:
    assert isinstance(exc, RequestValidationError)
    errors = [
        {k: v for k, v in e.items() if k in ("type", "loc", "msg", "input")} for e in exc.errors()
    ]
    first = errors[0] if errors else {}
    where = ".".join(str(p) for p in first.get("loc", ()))
    message = f"{where}: {first.get('msg', 'invalid request')}" if where else "invalid request"
    return error_response(422, message, detail=errors)


async def _unexpected(_request: Request, exc: Exception) -> JSONResponse:
    log.exception("unhandled error", exc_info=exc)
    return error_response(500, "internal server error", detail=type(exc).__name__)


def install(app: FastAPI) -> None:
    """Register the handlers that give every error the one format."""
    app.add_exception_handler(StarletteHTTPException, _http_error)
    app.add_exception_handler(usecase.UseCaseError, _usecase_error)
    app.add_exception_handler(RequestValidationError, _validation_error)
    app.add_exception_handler(Exception, _unexpected)


# OpenAPI: the error responses a route may give, one schema per status with examples on its
# fields (FastAPI drops a ``null`` member from an object example; a field example survives).
_EXAMPLES: dict[int, tuple[str, Any]] = {
    400: ("There was an error parsing the body", None),
    401: ("this request needs a bearer token", None),
    403: (
        "role 'viewer' may not do this; it needs 'experimenter' or above",
        {"role": "viewer", "needed": "experimenter"},
    ),
    404: ("no scenario with id 999999", None),
    405: ("Method Not Allowed", None),
    409: ("the request conflicts with the resource's current state", None),
    413: ("request body over 1048576 bytes", None),
    422: (
        "body.scenario_id: Field required",
        [{"type": "missing", "loc": ["body", "scenario_id"], "msg": "Field required"}],
    ),
    429: ("too many requests; retry after the Retry-After header's seconds", None),
    500: ("internal server error", "OperationalError"),
    503: ("the database is unreachable", None),
    504: (
        "planner 'move_base' on scenario 42 did not finish within 30 s (SIDEWALK_PLAN_TIMEOUT_S)",
        {"planner": "move_base", "scenario_id": 42, "timeout_s": 30.0},
    ),
}
BODY = (400, 413, 422)  # what a route with a JSON body adds: unreadable, too big, invalid


def error_schema(status: int) -> dict[str, Any]:
    """The JSON Schema of the one error format, with examples for ``status``."""
    code = CODES.get(status, "error")
    message, detail = _EXAMPLES.get(status, (code, None))
    return {
        "type": "object",
        "properties": {
            "error": {
                "type": "object",
                "properties": {
                    "code": {"type": "string", "examples": [code]},
                    "message": {"type": "string", "examples": [message]},
                    "detail": {
                        "description": "machine-readable specifics (null when there are none)",
                        "examples": [detail],
                    },
                },
                "required": ["code", "message", "detail"],
            }
        },
        "required": ["error"],
    }


ERROR_SCHEMA: dict[str, Any] = error_schema(500)


def responses(*statuses: int) -> dict[int | str, dict[str, Any]]:
    """``responses=`` for a route: the error format for each status."""
    return {
        s: {
            "description": CODES.get(s, "error"),
            "content": {"application/json": {"schema": error_schema(s)}},
        }
        for s in statuses
    }
