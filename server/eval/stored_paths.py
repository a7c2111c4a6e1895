"""Planned paths stored beside their scores (table ``scorepath``), for review and 3-D views.

A path is kept as the (N, 2) float64 array it was scored on, as little-endian bytes: 16 bytes
a point (a 10 m navfn path at 5 cm is about 4 kB), exact, so the dashboard's Hausdorff pair
(:mod:`server.eval.hausdorff_pair`) reproduces the stored distance to the last bit. Rows are
keyed like scores by (scenario, planner config) and inserted with the same ignore-duplicates
rule, in the same transaction as the scores they belong to.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray
from sqlalchemy.engine import Connection
from sqlmodel import Session, col, select

from server.db.models import ScorePath

#: Key of the encoded path in an evaluation result row (split off before the Score insert).
PATH_KEY = "path_xy_robot"
_DTYPE = np.dtype("<f8")


def encode_path(path_robot: ArrayLike) -> bytes:
    """(N, 2) metres -> little-endian float64 bytes (N may be 0: a failed plan)."""
    arr = np.asarray(path_robot, dtype=_DTYPE)
    if arr.size == 0:
        return b""
    if arr.ndim != 2 or arr.shape[1] != 2:
        msg = f"path_robot must have shape (N, 2) (x, y in metres); got shape {arr.shape}"
        raise ValueError(msg)
    return np.ascontiguousarray(arr).tobytes()


def decode_path(blob: bytes) -> NDArray[np.float64]:
    """The (N, 2) float64 array back from :func:`encode_path`'s bytes."""
    if len(blob) % (2 * _DTYPE.itemsize):
        msg = f"stored path has {len(blob)} bytes, not a whole number of (x, y) float64 pairs"
        raise ValueError(msg)
    return np.frombuffer(blob, dtype=_DTYPE).reshape(-1, 2).astype(np.float64)


def split_paths(
    rows: Sequence[dict[str, Any]],
) -> tuple[list[dict[str, Any]], list[tuple[int, bytes]]]:
    """Score rows without the path key, and (scenario_id, path bytes) for rows that had one."""
    scores: list[dict[str, Any]] = []
    paths: list[tuple[int, bytes]] = []
    for r in rows:
        if PATH_KEY in r:
            r = dict(r)
            paths.append((int(r["scenario_id"]), r.pop(PATH_KEY)))
        scores.append(r)
    return scores, paths


def insert_paths(
    conn: Connection, planner_config_id: int, paths: Sequence[tuple[int, bytes]]
) -> None:
    """Insert paths, ignoring any (scenario, config) already stored (like the scores)."""
    if not paths:
        return
    if conn.dialect.name == "postgresql":
        from sqlalchemy.dialects.postgresql import insert
    else:
        from sqlalchemy.dialects.sqlite import insert
    rows = [
        {
            "scenario_id": sid,
            "planner_config_id": planner_config_id,
            "n_points": len(blob) // (2 * _DTYPE.itemsize),
            "xy_robot": blob,
        }
        for sid, blob in paths
    ]
    stmt = insert(ScorePath).on_conflict_do_nothing(
        index_elements=["scenario_id", "planner_config_id"]
    )
    conn.execute(stmt, rows)


def load_paths(session: Session, scenario_id: int) -> dict[int, NDArray[np.float64]]:
    """planner_config_id -> stored path of one scenario (configs without one are absent)."""
    rows = session.exec(
        select(ScorePath.planner_config_id, ScorePath.xy_robot).where(
            col(ScorePath.scenario_id) == scenario_id
        )
    ).all()
    return {pc_id: decode_path(blob) for pc_id, blob in rows}
