"""Who the caller is (``/session``): the dashboard hides the controls its role may not use.

A caller is a bearer token (``Authorization`` header: the tab-only mode) or a cookie session:
``POST /session`` exchanges a token once for an HttpOnly, SameSite=Strict cookie,
``DELETE /session`` ends it. Signing in and out need no credentials of their own, so they sit
on ``sign_in_router``, outside the access guard of every other route.
"""

from __future__ import annotations

from typing import Any

from fastapi import APIRouter, Request, Response
from sqlmodel import Field, SQLModel

from server.api.config import ApiSettings
from server.api.deps import (
    SESSION_COOKIE,
    ApiSettingsDep,
    SessionDep,
    TokenDep,
    check_same_origin,
)
from server.api.errors import BODY, ApiError, responses
from server.api.review_models import SessionPublic
from server.db.models import ApiToken
from server.usecases import sessions
from server.usecases.tokens import role_rank

router = APIRouter(prefix="/session", tags=["session"])
sign_in_router = APIRouter(prefix="/session", tags=["session"])


class SignInRequest(SQLModel):
    token: str = Field(
        min_length=1,
        max_length=512,
        description="an API token (`sidewalk token create NAME --role ROLE`)",
        schema_extra={"examples": ["q3B0sX-...-example"]},
    )


def _session_dict(settings: ApiSettings, token: ApiToken | None, auth: str) -> dict[str, Any]:
    rank = role_rank(token.role) if token is not None else -1
    return {
        "authenticated": token is not None,
        "name": token.name if token is not None else None,
        "role": token.role if token is not None else None,
        "reads_open": settings.loopback_only,
        "can_annotate": rank >= role_rank("experimenter"),
        "can_plan": rank >= role_rank("experimenter"),
        "can_run_jobs": rank >= role_rank("admin"),
        "auth": auth if token is not None else "none",
    }


def _clear_cookie(response: Response, request: Request) -> None:
    response.delete_cookie(
        SESSION_COOKIE,
        path="/",
        secure=request.url.scheme == "https",
        httponly=True,
        samesite="strict",
    )


@sign_in_router.post(
    "",
    response_model=SessionPublic,
    summary="Sign in: exchange a token for a session cookie",
    responses=responses(401, 403, *BODY),
)
def create_session(
    request: Request,
    response: Response,
    session: SessionDep,
    settings: ApiSettingsDep,
    sign_in: SignInRequest,
) -> Any:
    """Check the token and set an HttpOnly, SameSite=Strict cookie ``sidewalk_session`` for
    ``SIDEWALK_API_SESSION_TTL_H`` hours (Secure over https); later requests from this
    browser need no Authorization header, and their writes must come from this server's own
    pages (``Origin``). 401 for an unknown or revoked token, 403 for a request from another
    site. A session ends at sign-out, at expiry, or when its token is revoked."""
    check_same_origin(request, settings, required=False)
    old = request.cookies.get(SESSION_COOKIE)
    if old:
        sessions.sign_out(session, old)  # a fresh secret per sign-in, never a reused one
    made = sessions.sign_in(session, sign_in.token, ttl_s=settings.session_ttl_h * 3600.0)
    if made is None:
        raise ApiError(
            401,
            "invalid or revoked token; ask an admin for one (`sidewalk token create`)",
            headers={"WWW-Authenticate": "Bearer"},
        )
    response.set_cookie(
        SESSION_COOKIE,
        made.secret,
        max_age=int(settings.session_ttl_h * 3600),
        path="/",
        secure=request.url.scheme == "https",
        httponly=True,
        samesite="strict",
    )
    return _session_dict(settings, made.token, "cookie")


@sign_in_router.delete(
    "",
    status_code=204,
    summary="Sign out: end the cookie session",
    responses=responses(403),
)
def delete_session(request: Request, session: SessionDep, settings: ApiSettingsDep) -> Response:
    """End this browser's session and clear its cookie (204 also when there was none, so
    signing out twice is harmless). A bearer token is not affected: revoke it with
    ``DELETE /tokens/{name}``. 403 for a request from another site."""
    secret = request.cookies.get(SESSION_COOKIE)
    if secret:
        check_same_origin(request, settings, required=True)
        sessions.sign_out(session, secret)
    response = Response(status_code=204)
    _clear_cookie(response, request)
    return response


@router.get(
    "",
    response_model=SessionPublic,
    summary="The caller's token and role",
)
def read_session(request: Request, settings: ApiSettingsDep, token: TokenDep) -> Any:
    """The caller's token name and role (from the bearer header or the session cookie, as
    ``auth`` says), and what that role may do (annotate and plan: experimenter; jobs, imports
    and tokens: admin). Without either: not authenticated, reads open only when the server
    binds loopback (otherwise this answers 401 like every read)."""
    return _session_dict(settings, token, getattr(request.state, "auth", "none"))
