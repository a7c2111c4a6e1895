"""Dependencies as ``Annotated`` aliases: database, settings, the caller's token and roles."""

from __future__ import annotations

from collections.abc import AsyncGenerator, Callable, Coroutine
from typing import Annotated, Any
from urllib.parse import urlsplit

from fastapi import Depends, Request
from fastapi.concurrency import run_in_threadpool
from fastapi.security import HTTPAuthorizationCredentials, HTTPBearer
from sqlalchemy.engine import Engine
from sqlmodel import Session

from server.api.config import ApiSettings
from server.api.errors import ApiError
from server.db.models import ApiToken
from server.usecases.sessions import session_token
from server.usecases.tokens import authenticate, role_rank

_bearer = HTTPBearer(auto_error=False, description="`Authorization: Bearer <token>`")
_CHALLENGE = {"WWW-Authenticate": "Bearer"}
WRITE_METHODS = frozenset({"POST", "PUT", "PATCH", "DELETE"})  # always need a token
SESSION_COOKIE = "sidewalk_session"  # HttpOnly, SameSite=Strict (routes/session.py sets it)


# The dependencies that do no I/O are ``async def``: FastAPI runs a sync dependency in its
# thread pool, and each such hop cost a busy list request more than its database queries
# (bench/bench_api_load.py). Those that touch the database hop only when they do.


async def get_api_settings(request: Request) -> ApiSettings:
    return request.app.state.api_settings


async def get_db_engine() -> Engine:
    from server.db.engine import get_engine

    return get_engine()  # cached: no I/O after the first call (which connects nothing)


async def get_db(
    engine: Annotated[Engine, Depends(get_db_engine)],
) -> AsyncGenerator[Session, None]:
    session = Session(engine)  # connects on first use, in whichever thread uses it
    try:
        yield session
    finally:
        # Closing a session that used the database returns its connection (a rollback: I/O).
        if session.in_transaction():
            await run_in_threadpool(session.close)
        else:
            session.close()


ApiSettingsDep = Annotated[ApiSettings, Depends(get_api_settings)]
EngineDep = Annotated[Engine, Depends(get_db_engine)]
SessionDep = Annotated[Session, Depends(get_db)]


def own_origins(request: Request, settings: ApiSettings) -> list[str]:
    """The origins a cookie session's writes may come from: this server as the request
    reached it (scheme://host[:port]) and ``SIDEWALK_API_TRUSTED_ORIGINS``."""
    own = f"{request.url.scheme}://{request.url.netloc}".lower()
    return [own, *(o.strip().rstrip("/").lower() for o in settings.trusted_origins)]


def check_same_origin(request: Request, settings: ApiSettings, *, required: bool) -> None:
    """403 unless the request's ``Origin`` (else ``Referer``) is one of :func:`own_origins`.

    A browser attaches cookies to a form another site posts here, and SameSite=Strict is the
    first guard; this is the second, for browsers or proxies that drop SameSite. ``Origin``
    cannot be set by a page's script, so a cross-site page cannot pass. ``required``: refuse
    a request with neither header (a cookie-authenticated write); else only check one given.
    """
    origin = request.headers.get("origin")
    source = "Origin"
    if origin is None and (referer := request.headers.get("referer")):
        parts = urlsplit(referer)
        origin, source = f"{parts.scheme}://{parts.netloc}", "Referer"
    allowed = own_origins(request, settings)
    if origin is None:
        if not required:
            return
        raise ApiError(
            403,
            f"{request.method} with a session cookie needs an Origin or Referer header naming "
            f"this server ({allowed[0]}); scripts should send the token as a bearer header",
            code="cross_site_refused",
            detail={"origin": None, "allowed": allowed},
        )
    if origin.rstrip("/").lower() not in allowed:
        raise ApiError(
            403,
            f"cross-site request refused: {source} {origin} is not this server "
            f"({', '.join(allowed)}); a page of another site may not write with your session",
            code="cross_site_refused",
            detail={"origin": origin, "allowed": allowed},
        )


async def get_token(
    request: Request,
    session: SessionDep,
    settings: ApiSettingsDep,
    credentials: Annotated[HTTPAuthorizationCredentials | None, Depends(_bearer)],
) -> ApiToken | None:
    """The caller's token row, from the Authorization header (401 for a bad token) or else
    the session cookie (writes checked for their origin first; an ended or expired session
    counts as none); None without either. ``request.state.auth`` says which."""
    request.state.auth = "none"
    if credentials is not None:
        row = await run_in_threadpool(authenticate, session, credentials.credentials)
        if row is None:
            raise ApiError(401, "invalid or revoked token", headers=_CHALLENGE)
        request.state.auth = "bearer"
        return row
    secret = request.cookies.get(SESSION_COOKIE)
    if not secret:
        return None
    if request.method in WRITE_METHODS:
        check_same_origin(request, settings, required=True)
    row = await run_in_threadpool(session_token, session, secret)
    if row is not None:
        request.state.auth = "cookie"
    return row


TokenDep = Annotated[ApiToken | None, Depends(get_token)]


async def access_guard(request: Request, settings: ApiSettingsDep, token: TokenDep) -> None:
    """Writes always need a token or a session; reads need one unless the server binds
    loopback only."""
    if token is not None:
        return
    how = "a bearer token or a session (sign in: POST /api/v1/session)"
    if request.cookies.get(SESSION_COOKIE):
        how += "; this request's session has ended or expired"
    if request.method in WRITE_METHODS:
        raise ApiError(401, f"this request needs {how}", headers=_CHALLENGE)
    if not settings.loopback_only:
        raise ApiError(
            401,
            f"the server binds {settings.host}, so reads need {how}",
            headers=_CHALLENGE,
        )


def require_role(role: str) -> Callable[[ApiToken | None], Coroutine[Any, Any, ApiToken]]:
    """A dependency that needs a token of at least ``role``."""
    needed = role_rank(role)

    async def check(token: TokenDep) -> ApiToken:
        if token is None:
            raise ApiError(401, f"this request needs a bearer token ({role})", headers=_CHALLENGE)
        if role_rank(token.role) < needed:
            raise ApiError(
                403,
                f"role '{token.role}' may not do this; it needs '{role}' or above",
                detail={"role": token.role, "needed": role},
            )
        return token

    return check


ExperimenterDep = Annotated[ApiToken, Depends(require_role("experimenter"))]
AdminDep = Annotated[ApiToken, Depends(require_role("admin"))]
