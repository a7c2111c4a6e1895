"""Dependencies as ``Annotated`` aliases: database, settings, the caller's token and roles."""

from __future__ import annotations

from collections.abc import Callable, Generator
from typing import Annotated
from urllib.parse import urlsplit

from fastapi import Depends, Request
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


def get_api_settings(request: Request) -> ApiSettings:
    return request.app.state.api_settings


def get_db_engine() -> Engine:
    from server.db.engine import get_engine

    return get_engine()


def get_db(engine: Annotated[Engine, Depends(get_db_engine)]) -> Generator[Session, None, None]:
    with Session(engine) as session:
        yield session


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


def get_token(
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
        row = authenticate(session, credentials.credentials)
        if row is None:
            raise ApiError(401, "invalid or revoked token", headers=_CHALLENGE)
        request.state.auth = "bearer"
        return row
    secret = request.cookies.get(SESSION_COOKIE)
    if not secret:
        return None
    if request.method in WRITE_METHODS:
        check_same_origin(request, settings, required=True)
    row = session_token(session, secret)
    if row is not None:
        request.state.auth = "cookie"
    return row


TokenDep = Annotated[ApiToken | None, Depends(get_token)]


def access_guard(request: Request, settings: ApiSettingsDep, token: TokenDep) -> None:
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


def require_role(role: str) -> Callable[[ApiToken | None], ApiToken]:
    """A dependency that needs a token of at least ``role``."""
    needed = role_rank(role)

    def check(token: TokenDep) -> ApiToken:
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
