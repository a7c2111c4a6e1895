"""Reviewers' annotations: failure-reason tags and a note on a scenario or a bag's time range
(``/annotations``)."""

from __future__ import annotations

from collections.abc import Sequence
from datetime import UTC, datetime
from typing import Any

from sqlmodel import Session, col, or_, select

from server.db.models import Annotation, ApiToken, Bag, Scenario
from server.usecases.errors import Forbidden, InvalidInput, NotFound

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
            raise InvalidInput("tags: a tag may not be empty")
        if t not in out:
            out.append(t)
    unknown = [t for t in out if t not in vocabulary]
    if unknown and OPEN_TAG not in vocabulary:
        raise InvalidInput(
            f"unknown tag(s) {', '.join(unknown)}; allowed: {', '.join(vocabulary)}",
            detail={"unknown": unknown, "allowed": list(vocabulary)},
        )
    return out


def _target(
    session: Session,
    scenario_id: int | None,
    bag_id: int | None,
    t_start: float | None,
    t_end: float | None,
) -> None:
    if (scenario_id is None) == (bag_id is None):
        raise InvalidInput(
            "give exactly one of scenario_id or bag_id",
            detail={"scenario_id": scenario_id, "bag_id": bag_id},
        )
    if scenario_id is not None:
        if t_start is not None or t_end is not None:
            raise InvalidInput("t_start and t_end go with bag_id, not scenario_id")
        if session.get(Scenario, scenario_id) is None:
            raise NotFound(f"no scenario {scenario_id}")
        return
    if t_start is None or t_end is None:
        raise InvalidInput("a bag annotation needs t_start and t_end (seconds)")
    if t_end < t_start:
        raise InvalidInput(
            f"t_end ({t_end}) is before t_start ({t_start})",
            detail={"t_start": t_start, "t_end": t_end},
        )
    bag = session.get(Bag, bag_id)
    if bag is None:
        raise NotFound(f"no bag {bag_id}")
    if t_end > bag.duration_s + 1e-6:
        raise InvalidInput(
            f"t_end ({t_end}) is past the end of bag {bag.id} ({bag.duration_s:.3f} s)",
            detail={"t_end": t_end, "duration_s": bag.duration_s},
        )


def _note_or_tags(tags: Sequence[str], note: str) -> None:
    if not tags and not note.strip():
        raise InvalidInput("an annotation needs at least one tag or a note")


def create_annotation(
    session: Session,
    *,
    author: str,
    vocabulary: Sequence[str],
    scenario_id: int | None = None,
    bag_id: int | None = None,
    t_start: float | None = None,
    t_end: float | None = None,
    tags: Sequence[str] = (),
    note: str = "",
) -> dict[str, Any]:
    """Annotate a scenario, or a bag's range [t_start, t_end] (s since its first odometry
    message); exactly one target, at least one tag or a note, tags from ``vocabulary``."""
    tags = check_tags(tags, vocabulary)
    _note_or_tags(tags, note)
    _target(session, scenario_id, bag_id, t_start, t_end)
    row = Annotation(
        scenario_id=scenario_id,
        bag_id=bag_id,
        t_start_s=t_start,
        t_end_s=t_end,
        tags=tags,
        note=note,
        author=author,
    )
    session.add(row)
    session.commit()
    session.refresh(row)
    return to_dict(row)


def _get(session: Session, annotation_id: int) -> Annotation:
    row = session.get(Annotation, annotation_id)
    if row is None:
        raise NotFound(f"no annotation {annotation_id}")
    return row


def check_owner(row: Annotation, token: ApiToken) -> None:
    """Only the author (the token that wrote it) or an admin may change an annotation."""
    if token.role == "admin" or token.name == row.author:
        return
    raise Forbidden(
        f"annotation {row.id} belongs to '{row.author}': only its author or an admin may change it",
        detail={"author": row.author, "token": token.name},
    )


def get_annotation(session: Session, annotation_id: int) -> dict[str, Any]:
    return to_dict(_get(session, annotation_id))


def list_annotations(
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


def update_annotation(
    session: Session,
    annotation_id: int,
    *,
    token: ApiToken,
    vocabulary: Sequence[str],
    tags: Sequence[str] | None = None,
    note: str | None = None,
) -> dict[str, Any]:
    """Change the tags and/or the note (None: keep); only the author or an admin may."""
    row = _get(session, annotation_id)
    check_owner(row, token)
    tags = check_tags(tags, vocabulary) if tags is not None else list(row.tags)
    note = note if note is not None else row.note
    _note_or_tags(tags, note)
    row.tags = tags
    row.note = note
    row.updated_at = datetime.now(UTC)
    session.add(row)
    session.commit()
    session.refresh(row)
    return to_dict(row)


def delete_annotation(session: Session, annotation_id: int, *, token: ApiToken) -> None:
    """Delete an annotation; only its author or an admin may."""
    row = _get(session, annotation_id)
    check_owner(row, token)
    session.delete(row)
    session.commit()
