"""Bearer tokens and roles: viewer < experimenter < admin.

Tokens are ``secrets.token_urlsafe(32)``; only their SHA-256 is stored, and a request's token
is found by the hash of what it presents (compared again in constant time), so the database
never holds a usable secret. Every write (POST/PUT/PATCH/DELETE) needs a token; reads need one
only when the server binds a non-loopback address.
"""

from __future__ import annotations

import hashlib
import hmac
import secrets
from datetime import UTC, datetime
from typing import Literal, get_args

from sqlmodel import Session, select

from server.db.models import ApiToken

Role = Literal["viewer", "experimenter", "admin"]
ROLES: tuple[str, ...] = get_args(Role)
WRITE_METHODS = frozenset({"POST", "PUT", "PATCH", "DELETE"})


def role_rank(role: str) -> int:
    """Position of ``role`` in viewer < experimenter < admin."""
    if role not in ROLES:
        msg = f"unknown role '{role}' (roles: {', '.join(ROLES)})"
        raise ValueError(msg)
    return ROLES.index(role)


def hash_token(token: str) -> str:
    """Hex SHA-256 of a token (what the database stores)."""
    return hashlib.sha256(token.encode()).hexdigest()


def create_token(session: Session, *, name: str, role: str) -> tuple[ApiToken, str]:
    """A new token row and the token itself (shown once, never stored)."""
    role_rank(role)
    if session.exec(select(ApiToken).where(ApiToken.name == name)).first() is not None:
        msg = f"a token named '{name}' already exists"
        raise ValueError(msg)
    token = secrets.token_urlsafe(32)
    row = ApiToken(name=name, role=role, token_hash=hash_token(token))
    session.add(row)
    session.commit()
    session.refresh(row)
    return row, token


def list_tokens(session: Session) -> list[ApiToken]:
    return list(session.exec(select(ApiToken).order_by(ApiToken.id)).all())


def revoke_token(session: Session, name: str) -> ApiToken:
    row = session.exec(select(ApiToken).where(ApiToken.name == name)).first()
    if row is None:
        msg = f"no token named '{name}'"
        raise LookupError(msg)
    row.revoked = True
    session.add(row)
    session.commit()
    session.refresh(row)
    return row


LAST_USED_RESOLUTION_S = 60.0  # last_used_at is rewritten at most this often per token


def authenticate(session: Session, token: str) -> ApiToken | None:
    """The live token row for ``token`` (None when unknown or revoked); records its use.

    The use is written at most once a minute: a write on every read request would serialise
    all readers behind SQLite's single writer.
    """
    digest = hash_token(token)
    row = session.exec(select(ApiToken).where(ApiToken.token_hash == digest)).first()
    if row is None or not hmac.compare_digest(row.token_hash, digest) or row.revoked:
        return None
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
