"""Typed query helpers over sqlmodel."""

from __future__ import annotations

from typing import Any

from sqlmodel.sql.expression import Select


def select_columns(*entities: Any) -> Select[*tuple[Any, ...]]:
    """``sqlmodel.select`` of two or more columns or models; each row is a tuple.

    sqlmodel's overloads type at most four entities, so a wider select matches none of them
    although it runs; this builds the same statement (``select`` returns ``Select(*entities)``
    for two or more) with the rows typed ``tuple[Any, ...]``.
    """
    if len(entities) < 2:
        raise ValueError(f"select_columns needs two or more entities, got {len(entities)}")
    return Select(*entities)
