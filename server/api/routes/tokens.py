from __future__ import annotations

from typing import Annotated, Any

from fastapi import APIRouter, Path

from server.api.admin_models import TokenCreate, TokenCreated, TokenPublic, TokensPublic
from server.api.deps import AdminDep, SessionDep
from server.api.errors import BODY, responses
from server.api.models import NO_NUL
from server.usecases import tokens

router = APIRouter(prefix="/tokens", tags=["tokens"])
_ADMIN = responses(401, 403)


@router.get("", response_model=TokensPublic, responses=_ADMIN)
def read_tokens(session: SessionDep, _token: AdminDep) -> Any:
    """Every token (name, role, last use, revoked); needs an ``admin`` token. Never the
    secrets: only their SHA-256 is stored."""
    rows = [tokens.token_dict(r) for r in tokens.list_tokens(session)]
    return {"data": rows, "count": len(rows)}


@router.post(
    "", response_model=TokenCreated, status_code=201, responses=responses(401, 403, 409, *BODY)
)
def create_token(session: SessionDep, _token: AdminDep, body: TokenCreate) -> Any:
    """Create a token; the response holds it this one time. Needs an ``admin`` token."""
    row, secret = tokens.create_token(session, name=body.name, role=body.role)
    return {**tokens.token_dict(row), "token": secret}


TokenName = Annotated[
    str, Path(pattern=NO_NUL, max_length=200, description="the token's name", examples=["tablet-1"])
]


@router.delete("/{name}", response_model=TokenPublic, responses=responses(401, 403, 404, 409, 422))
def revoke_token(session: SessionDep, token: AdminDep, name: TokenName) -> Any:
    """Revoke a token by name (kept, marked revoked, refused from now on); needs ``admin``.
    An admin cannot revoke the token it is using (409), so a lab never locks itself out."""
    return tokens.token_dict(tokens.revoke_token(session, name, by=token.name))
