"""Browser sessions: a bearer token exchanged once for a cookie (``POST /session``).

The cookie holds a random secret (``secrets.token_urlsafe(32)``); the database holds only its
SHA-256, the token it stands for and when it expires, so a copy of the database opens no
session. A session acts with its token's role and ends with it: a revoked token ends every
session made from it at once, because each request checks the token again.
"""

from __future__ import annotations

import hmac
import secrets
from dataclasses import dataclass
from datetime import UTC, datetime, timedelta

from sqlmodel import Session, col, delete, select

from server.db.models import ApiToken, WebSession
from server.usecases.errors import InvalidInput
from server.usecases.tokens import authenticate, hash_token, record_use


@dataclass(frozen=True)
class SignedIn:
    """A new session: its token row and the cookie's secret (sent once, never stored)."""

    token: ApiToken
    secret: str
    expires_at: datetime


def sign_in(session: Session, token: str, *, ttl_s: float) -> SignedIn | None:
    """A session for ``token`` lasting ``ttl_s`` seconds; None for an unknown or revoked
    token (the caller answers 401). Expired sessions are swept here, so the table stays small
    without a timer."""
    if not ttl_s > 0:
        raise InvalidInput(f"session lifetime must be > 0 s (got {ttl_s})")
    row = authenticate(session, token.strip())
    if row is None:
        return None
    now = datetime.now(UTC)
    session.exec(delete(WebSession).where(col(WebSession.expires_at) <= now))
    secret = secrets.token_urlsafe(32)
    expires_at = now + timedelta(seconds=ttl_s)
    assert row.id is not None
    session.add(WebSession(token_id=row.id, session_hash=hash_token(secret), expires_at=expires_at))
    session.commit()
    session.refresh(row)
    return SignedIn(row, secret, expires_at)


def session_token(session: Session, secret: str) -> ApiToken | None:
    """The live token behind a session cookie; None when the session is unknown, ended,
    expired, or its token revoked (the request then counts as anonymous)."""
    digest = hash_token(secret)
    found = session.exec(
        select(WebSession, ApiToken)
        .join(ApiToken, col(ApiToken.id) == col(WebSession.token_id))
        .where(WebSession.session_hash == digest)
    ).first()
    if found is None:
        return None
    web, token = found
    if not hmac.compare_digest(web.session_hash, digest) or token.revoked:
        return None
    if web.expires_at <= datetime.now(UTC):
        return None
    return record_use(session, token)


def sign_out(session: Session, secret: str) -> bool:
    """End the session of ``secret``; False when there was none (already ended or expired)."""
    result = session.exec(
        delete(WebSession).where(col(WebSession.session_hash) == hash_token(secret))
    )
    session.commit()
    return bool(result.rowcount)
