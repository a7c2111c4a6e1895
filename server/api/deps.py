"""Dependencies as ``Annotated`` aliases: database, settings, the caller's token and roles."""

from __future__ import annotations

from collections.abc import Callable, Generator
from typing import Annotated

from fastapi import Depends, Request
from fastapi.security import HTTPAuthorizationCredentials, HTTPBearer
from sqlalchemy.engine import Engine
from sqlmodel import Session

from server.api.config import ApiSettings
from server.api.errors import ApiError
from server.api.security import WRITE_METHODS, authenticate, role_rank
from server.db.models import ApiToken

_bearer = HTTPBearer(auto_error=False, description="`Authorization: Bearer <token>`")
_CHALLENGE = {"WWW-Authenticate": "Bearer"}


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


def get_token(
    session: SessionDep,
    credentials: Annotated[HTTPAuthorizationCredentials | None, Depends(_bearer)],
) -> ApiToken | None:
    """The caller's token row; None without an Authorization header; 401 for a bad token."""
    if credentials is None:
        return None
    row = authenticate(session, credentials.credentials)
    if row is None:
        raise ApiError(401, "invalid or revoked token", headers=_CHALLENGE)
    return row


TokenDep = Annotated[ApiToken | None, Depends(get_token)]


def access_guard(request: Request, settings: ApiSettingsDep, token: TokenDep) -> None:
    """Writes always need a token; reads need one unless the server binds loopback only."""
    if token is not None:
        return
    if request.method in WRITE_METHODS:
        raise ApiError(401, "this request needs a bearer token", headers=_CHALLENGE)
    if not settings.loopback_only:
        raise ApiError(
            401,
            f"the server binds {settings.host}, so reads need a bearer token",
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
