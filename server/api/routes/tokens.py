from __future__ import annotations

from typing import Annotated, Any

from fastapi import APIRouter, Path

from server.api import security
from server.api.admin_models import TokenCreate, TokenCreated, TokenPublic, TokensPublic
from server.api.deps import AdminDep, SessionDep
from server.api.errors import BODY, ApiError, not_found, responses
from server.api.models import NO_NUL

router = APIRouter(prefix="/tokens", tags=["tokens"])
_ADMIN = responses(401, 403)


def _public(row: Any) -> dict[str, Any]:
    return {k: getattr(row, k) for k in TokenPublic.model_fields}


@router.get("", response_model=TokensPublic, responses=_ADMIN)
def read_tokens(session: SessionDep, _token: AdminDep) -> Any:
    """Every token (name, role, last use, revoked); needs an ``admin`` token. Never the
    secrets: only their SHA-256 is stored."""
    rows = security.list_tokens(session)
    return {"data": [_public(r) for r in rows], "count": len(rows)}


@router.post(
    "", response_model=TokenCreated, status_code=201, responses=responses(401, 403, 409, *BODY)
)
def create_token(session: SessionDep, _token: AdminDep, body: TokenCreate) -> Any:
    """Create a token; the response holds it this one time. Needs an ``admin`` token."""
    try:
        row, token = security.create_token(session, name=body.name, role=body.role)
    except ValueError as exc:
        raise ApiError(409, str(exc)) from exc
    return {**_public(row), "token": token}


TokenName = Annotated[
    str, Path(pattern=NO_NUL, max_length=200, description="the token's name", examples=["tablet-1"])
]


@router.delete("/{name}", response_model=TokenPublic, responses=responses(401, 403, 404, 409, 422))
def revoke_token(session: SessionDep, token: AdminDep, name: TokenName) -> Any:
    """Revoke a token by name (kept, marked revoked, refused from now on); needs ``admin``.
    An admin cannot revoke the token it is using (409), so a lab never locks itself out."""
    if name == token.name:
        raise ApiError(409, f"'{name}' is the token of this request; revoke it with another")
    try:
        row = security.revoke_token(session, name)
    except LookupError as exc:
        raise not_found(str(exc)) from exc
    return _public(row)
