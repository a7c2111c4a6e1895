"""Bearer tokens of the REST API and their roles: viewer < experimenter < admin
(``sidewalk token``, ``/tokens``, every authenticated request).

Tokens are ``secrets.token_urlsafe(32)``; only their SHA-256 is stored, and a request's token
is found by the hash of what it presents (compared again in constant time), so the database
never holds a usable secret.
"""

from __future__ import annotations

import hashlib
import hmac
import secrets
from datetime import UTC, datetime
from typing import Any, Literal, get_args

from sqlmodel import Session, col, select

from server.db.models import ApiToken
from server.usecases.errors import Conflict, InvalidInput, NotFound

Role = Literal["viewer", "experimenter", "admin"]
ROLES: tuple[str, ...] = get_args(Role)
LAST_USED_RESOLUTION_S = 60.0  # last_used_at is rewritten at most this often per token


def role_rank(role: str) -> int:
    """Position of ``role`` in viewer < experimenter < admin."""
    if role not in ROLES:
        raise InvalidInput(f"unknown role '{role}' (roles: {', '.join(ROLES)})")
    return ROLES.index(role)


def hash_token(token: str) -> str:
    """Hex SHA-256 of a token (what the database stores)."""
    return hashlib.sha256(token.encode()).hexdigest()


def token_dict(row: ApiToken) -> dict[str, Any]:
    """A token as listed: name, role, dates, revoked; never a secret."""
    return {
        "id": row.id,
        "name": row.name,
        "role": row.role,
        "created_at": row.created_at,
        "last_used_at": row.last_used_at,
        "revoked": row.revoked,
    }


def create_token(session: Session, *, name: str, role: str) -> tuple[ApiToken, str]:
    """A new token row and the token itself (to show once, never stored); ``InvalidInput``
    for an unknown role or an empty name, ``Conflict`` for a name already taken."""
    role_rank(role)
    if not name.strip():
        raise InvalidInput("token name is empty")
    if session.exec(select(ApiToken).where(ApiToken.name == name)).first() is not None:
        raise Conflict(f"a token named '{name}' already exists; pick another name")
    token = secrets.token_urlsafe(32)
    row = ApiToken(name=name, role=role, token_hash=hash_token(token))
    session.add(row)
    session.commit()
    session.refresh(row)
    return row, token


def list_tokens(session: Session) -> list[ApiToken]:
    """Every token, oldest first."""
    return list(session.exec(select(ApiToken).order_by(col(ApiToken.id))).all())


def revoke_token(session: Session, name: str, *, by: str | None = None) -> ApiToken:
    """Mark the token ``name`` revoked (refused from now on; the row is kept). ``by`` is the
    token making the request: it may not revoke itself, so a lab never locks itself out."""
    if by is not None and name == by:
        raise Conflict(f"'{name}' is the token of this request; revoke it with another")
    row = session.exec(select(ApiToken).where(ApiToken.name == name)).first()
    if row is None:
        raise NotFound(f"no token named '{name}'; `sidewalk token list` shows them")
    row.revoked = True
    session.add(row)
    session.commit()
    session.refresh(row)
    return row


def authenticate(session: Session, token: str) -> ApiToken | None:
    """The live token row for ``token`` (None when unknown or revoked); records its use.

    The use is written at most once a minute: a write on every read request would serialise
    all readers behind SQLite's single writer.
    """
    digest = hash_token(token)
    row = session.exec(select(ApiToken).where(ApiToken.token_hash == digest)).first()
    if row is None or not hmac.compare_digest(row.token_hash, digest) or row.revoked:
        return None
    return record_use(session, row)


def record_use(session: Session, row: ApiToken) -> ApiToken:
    """Set ``last_used_at`` to now, at most once per ``LAST_USED_RESOLUTION_S`` (a bearer
    request or a cookie session of the token)."""
    now = datetime.now(UTC)
    last = row.last_used_at
    if last is not None and last.tzinfo is None:
        last = last.replace(tzinfo=UTC)
    if last is None or (now - last).total_seconds() >= LAST_USED_RESOLUTION_S:
        row.last_used_at = now
        session.add(row)
        session.commit()
        session.refresh(row)
    return row
