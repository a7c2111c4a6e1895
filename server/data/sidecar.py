"""Sidecar label files beside the bags.

``tags.csv`` (SCAND-style, per bag)::

    bag,tags
    A_Jackal_AHG_Library_Thu_Oct_28_2.bag,"Sidewalk, With Traffic, Narrow Doorway"

``situations.csv`` (time ranges, written by ``sidewalk generate``; optional for real data)::

    bag,situation,t_start_s,t_end_s
    A_Jackal_SimPlaza_SimLibrary_Mon_Dec_14_1.bag,narrow_doorway,31.5,44.0

Times are seconds since the bag's first odometry message. ``bag`` may be given with or without
the ``.bag`` suffix.
"""

from __future__ import annotations

import csv
from dataclasses import dataclass
from pathlib import Path

TAGS_FILE = "tags.csv"
SITUATIONS_FILE = "situations.csv"


class SidecarError(ValueError):
    """A sidecar CSV is malformed (the message names file, line and field)."""


@dataclass(frozen=True)
class Situation:
    """A labelled time range of one bag."""

    label: str
    t_start_s: float
    t_end_s: float


def _key(name: str) -> str:
    name = Path(name.strip()).name
    return name[:-4] if name.endswith(".bag") else name


def _rows(path: Path, required: tuple[str, ...]) -> list[tuple[int, dict[str, str]]]:
    try:
        with path.open(newline="", encoding="utf-8") as fh:
            reader = csv.DictReader(fh)
            missing = [c for c in required if c not in (reader.fieldnames or [])]
            if missing:
                msg = (
                    f"{path}: missing column(s) {', '.join(missing)} (header: {reader.fieldnames})"
                )
                raise SidecarError(msg)
            return [(i + 2, row) for i, row in enumerate(reader)]
    except (OSError, UnicodeDecodeError, csv.Error) as exc:
        msg = f"{path}: cannot read CSV ({exc})"
        raise SidecarError(msg) from exc


def read_tags(path: Path) -> dict[str, list[str]]:
    """Bag stem -> SCAND tags (the free-text tag string split on commas)."""
    out: dict[str, list[str]] = {}
    for line, row in _rows(path, ("bag", "tags")):
        bag = (row.get("bag") or "").strip()
        if not bag:
            msg = f"{path}:{line}: field 'bag' is empty"
            raise SidecarError(msg)
        tags = [t.strip() for t in (row.get("tags") or "").split(",") if t.strip()]
        out.setdefault(_key(bag), []).extend(t for t in tags if t not in out.get(_key(bag), []))
    return out


def read_situations(path: Path) -> dict[str, list[Situation]]:
    """Bag stem -> labelled time ranges."""
    out: dict[str, list[Situation]] = {}
    for line, row in _rows(path, ("bag", "situation", "t_start_s", "t_end_s")):
        label = (row.get("situation") or "").strip()
        if not label:
            msg = f"{path}:{line}: field 'situation' is empty"
            raise SidecarError(msg)
        try:
            t0, t1 = float(row["t_start_s"]), float(row["t_end_s"])
        except (TypeError, ValueError) as exc:
            msg = f"{path}:{line}: fields 't_start_s'/'t_end_s' must be numbers ({exc})"
            raise SidecarError(msg) from exc
        if t1 < t0:
            msg = f"{path}:{line}: t_end_s {t1} is before t_start_s {t0}"
            raise SidecarError(msg)
        out.setdefault(_key(row["bag"]), []).append(Situation(label, t0, t1))
    return out


def labels_for(bag_file: str, table: dict[str, list]) -> list:
    """The rows of a sidecar table that belong to ``bag_file``."""
    return list(table.get(_key(bag_file), []))
