"""Reviewers' annotations: failure-reason tags and a note on a scenario or a bag's time range."""

from __future__ import annotations

from collections.abc import Sequence
from datetime import UTC, datetime
from typing import Any

from sqlmodel import Session, col, or_, select

from server.api.errors import ApiError, invalid, not_found
from server.api.models import AnnotationCreate, AnnotationUpdate
from server.db.models import Annotation, ApiToken, Bag, Scenario

OPEN_TAG = "other"  # with it in the vocabulary, tags outside the vocabulary are accepted


def to_dict(row: Annotation) -> dict[str, Any]:
    return {
        "id": row.id,
        "scenario_id": row.scenario_id,
        "bag_id": row.bag_id,
        "t_start": row.t_start_s,
        "t_end": row.t_end_s,
        "tags": list(row.tags),
        "note": row.note,
        "author": row.author,
        "created_at": row.created_at,
        "updated_at": row.updated_at,
    }


def check_tags(tags: Sequence[str], vocabulary: Sequence[str]) -> list[str]:
    """Stripped, de-duplicated tags (order kept); 422 naming the allowed tags for an unknown one
    unless the vocabulary includes ``other``."""
    out: list[str] = []
    for tag in tags:
        t = tag.strip()
        if not t:
            raise invalid("tags: a tag may not be empty")
        if t not in out:
            out.append(t)
    unknown = [t for t in out if t not in vocabulary]
    if unknown and OPEN_TAG not in vocabulary:
        raise invalid(
            f"unknown tag(s) {', '.join(unknown)}; allowed: {', '.join(vocabulary)}",
            detail={"unknown": unknown, "allowed": list(vocabulary)},
        )
    return out


def _target(session: Session, body: AnnotationCreate) -> None:
    if (body.scenario_id is None) == (body.bag_id is None):
        raise invalid(
            "give exactly one of scenario_id or bag_id",
            detail={"scenario_id": body.scenario_id, "bag_id": body.bag_id},
        )
    if body.scenario_id is not None:
        if body.t_start is not None or body.t_end is not None:
            raise invalid("t_start and t_end go with bag_id, not scenario_id")
        if session.get(Scenario, body.scenario_id) is None:
            raise not_found(f"no scenario {body.scenario_id}")
        return
    if body.t_start is None or body.t_end is None:
        raise invalid("a bag annotation needs t_start and t_end (seconds)")
    if body.t_end < body.t_start:
        raise invalid(
            f"t_end ({body.t_end}) is before t_start ({body.t_start})",
            detail={"t_start": body.t_start, "t_end": body.t_end},
        )
    bag = session.get(Bag, body.bag_id)
    if bag is None:
        raise not_found(f"no bag {body.bag_id}")
    if body.t_end > bag.duration_s + 1e-6:
        raise invalid(
            f"t_end ({body.t_end}) is past the end of bag {bag.id} ({bag.duration_s:.3f} s)",
            detail={"t_end": body.t_end, "duration_s": bag.duration_s},
        )


def _note_or_tags(tags: Sequence[str], note: str) -> None:
    if not tags and not note.strip():
        raise invalid("an annotation needs at least one tag or a note")


def create(
    session: Session, body: AnnotationCreate, author: str, vocabulary: Sequence[str]
) -> dict[str, Any]:
    tags = check_tags(body.tags, vocabulary)
    _note_or_tags(tags, body.note)
    _target(session, body)
    row = Annotation(
        scenario_id=body.scenario_id,
        bag_id=body.bag_id,
        t_start_s=body.t_start,
        t_end_s=body.t_end,
        tags=tags,
        note=body.note,
        author=author,
    )
    session.add(row)
    session.commit()
    session.refresh(row)
    return to_dict(row)


def _get(session: Session, annotation_id: int) -> Annotation:
    row = session.get(Annotation, annotation_id)
    if row is None:
        raise not_found(f"no annotation {annotation_id}")
    return row


def check_owner(row: Annotation, token: ApiToken) -> None:
    """Only the author (the token that wrote it) or an admin may change an annotation."""
    if token.role == "admin" or token.name == row.author:
        return
    raise ApiError(
        403,
        f"annotation {row.id} belongs to '{row.author}': only its author or an admin may change it",
        detail={"author": row.author, "token": token.name},
    )


def get(session: Session, annotation_id: int) -> dict[str, Any]:
    return to_dict(_get(session, annotation_id))


def list_(
    session: Session,
    *,
    scenario_id: int | None = None,
    bag_id: int | None = None,
    tag: str | None = None,
    author: str | None = None,
    limit: int = 50,
    offset: int = 0,
) -> tuple[list[dict[str, Any]], int]:
    """Newest first; ``bag_id`` matches the bag's ranges and its scenarios' annotations."""
    q = select(Annotation)
    if scenario_id is not None:
        q = q.where(Annotation.scenario_id == scenario_id)
    if bag_id is not None:
        of_bag = select(Scenario.id).where(Scenario.bag_id == bag_id)
        q = q.where(or_(Annotation.bag_id == bag_id, col(Annotation.scenario_id).in_(of_bag)))
    if author is not None:
        q = q.where(Annotation.author == author)
    rows = list(
        session.exec(q.order_by(col(Annotation.created_at).desc(), col(Annotation.id).desc()))
    )
    if tag is not None:  # tags are a JSON list: filtered here, portable across databases
        rows = [r for r in rows if tag in r.tags]
    return [to_dict(r) for r in rows[offset : offset + limit]], len(rows)


def update(
    session: Session,
    annotation_id: int,
    body: AnnotationUpdate,
    vocabulary: Sequence[str],
    token: ApiToken,
) -> dict[str, Any]:
    row = _get(session, annotation_id)
    check_owner(row, token)
    tags = check_tags(body.tags, vocabulary) if body.tags is not None else list(row.tags)
    note = body.note if body.note is not None else row.note
    _note_or_tags(tags, note)
    row.tags = tags
    row.note = note
    row.updated_at = datetime.now(UTC)
    session.add(row)
    session.commit()
    session.refresh(row)
    return to_dict(row)


def delete(session: Session, annotation_id: int, token: ApiToken) -> None:
    row = _get(session, annotation_id)
    check_owner(row, token)
    session.delete(row)
    session.commit()
