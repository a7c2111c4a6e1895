"""One error format for every error: ``{"error": {"code", "message", "detail"}}``."""

from __future__ import annotations

import logging
from typing import Any

from fastapi import FastAPI, Request
from fastapi.encoders import jsonable_encoder
from fastapi.exceptions import RequestValidationError
from fastapi.responses import JSONResponse
from starlette.exceptions import HTTPException as StarletteHTTPException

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
    500: "internal_error",
    503: "unavailable",
}


class ApiError(StarletteHTTPException):
    """An HTTP error with an explicit code and detail (raised by handlers and services)."""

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
    headers: dict[str, str] | None = None,
) -> JSONResponse:
    return JSONResponse(
        error_body(code or CODES.get(status_code, "error"), message, detail),
        status_code=status_code,
        headers=headers,
    )


async def _http_error(_request: Request, exc: Exception) -> JSONResponse:
    assert isinstance(exc, StarletteHTTPException)
    if isinstance(exc, ApiError):
        return error_response(
            exc.status_code, exc.message, code=exc.code, detail=exc.extra, headers=exc.headers
        )
    message = exc.detail if isinstance(exc.detail, str) else CODES.get(exc.status_code, "error")
    detail = None if isinstance(exc.detail, str) else exc.detail
    return error_response(exc.status_code, message, detail=detail, headers=exc.headers)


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
    app.add_exception_handler(RequestValidationError, _validation_error)
    app.add_exception_handler(Exception, _unexpected)


# OpenAPI: the error responses every route may give.
ERROR_SCHEMA: dict[str, Any] = {
    "type": "object",
    "properties": {
        "error": {
            "type": "object",
            "properties": {
                "code": {"type": "string"},
                "message": {"type": "string"},
                "detail": {},
            },
            "required": ["code", "message", "detail"],
        }
    },
}


def responses(*statuses: int) -> dict[int | str, dict[str, Any]]:
    """``responses=`` for a route: the error format for each status."""
    return {
        s: {
            "description": CODES.get(s, "error"),
            "content": {
                "application/json": {
                    "schema": ERROR_SCHEMA,
                    "example": error_body(CODES.get(s, "error"), "…", None),
                }
            },
        }
        for s in statuses
    }
