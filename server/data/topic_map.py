"""The topic map (which topics to read per robot) and robot recognition."""

from __future__ import annotations

import hashlib
import json
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path

import yaml

DEFAULT_TOPIC_MAP = Path(__file__).with_name("robots.yaml")


class TopicMapError(ValueError):
    """The topic-map file is malformed."""


@dataclass(frozen=True)
class Extrinsics:
    """base_frame <- lidar frame, as translation (m) and roll/pitch/yaw (deg)."""

    xyz_m: tuple[float, float, float]
    rpy_deg: tuple[float, float, float]


@dataclass(frozen=True)
class RobotTopics:
    """What to read for one robot."""

    name: str
    file_name_token: str
    odometry: tuple[str, ...]
    lidar: tuple[str, ...]
    joystick: tuple[str, ...]
    cameras: tuple[str, ...]
    signature: tuple[str, ...]
    base_frame: str
    lidar_extrinsics: Extrinsics


@dataclass(frozen=True)
class TopicMap:
    """All robots plus the synthetic-only topics."""

    robots: Mapping[str, RobotTopics]
    people_gt: str
    synthetic_marker: str
    digest: str  # sha256 of the file's parsed content, part of the ingest parameters


def _tuple(doc: Mapping[str, object], key: str, where: str) -> tuple[str, ...]:
    value = doc.get(key, [])
    if not isinstance(value, list) or not all(isinstance(v, str) for v in value):
        msg = f"{where}: field '{key}' must be a list of topic names"
        raise TopicMapError(msg)
    return tuple(value)


def load_topic_map(path: Path | None = None) -> TopicMap:
    """Parse a topic-map YAML file (default: the shipped ``robots.yaml``)."""
    path = path or DEFAULT_TOPIC_MAP
    try:
        doc = yaml.safe_load(path.read_text())
    except (OSError, yaml.YAMLError) as exc:
        msg = f"{path}: cannot read topic map ({exc})"
        raise TopicMapError(msg) from exc
    if not isinstance(doc, dict) or not isinstance(doc.get("robots"), dict):
        msg = f"{path}: expected a mapping with a 'robots' key"
        raise TopicMapError(msg)
    robots: dict[str, RobotTopics] = {}
    for name, entry in doc["robots"].items():
        where = f"{path}: robots.{name}"
        if not isinstance(entry, dict):
            msg = f"{where}: must be a mapping"
            raise TopicMapError(msg)
        ext = entry.get("lidar_extrinsics", {}) or {}
        try:
            xyz = tuple(float(v) for v in ext.get("xyz_m", [0.0, 0.0, 0.0]))
            rpy = tuple(float(v) for v in ext.get("rpy_deg", [0.0, 0.0, 0.0]))
        except (TypeError, ValueError) as exc:
            msg = f"{where}.lidar_extrinsics: numbers expected ({exc})"
            raise TopicMapError(msg) from exc
        if len(xyz) != 3 or len(rpy) != 3:
            msg = f"{where}.lidar_extrinsics: xyz_m and rpy_deg need 3 numbers each"
            raise TopicMapError(msg)
        odometry = _tuple(entry, "odometry", where)
        if not odometry:
            msg = f"{where}: field 'odometry' must name at least one topic"
            raise TopicMapError(msg)
        robots[name] = RobotTopics(
            name=name,
            file_name_token=str(entry.get("file_name_token", name)),
            odometry=odometry,
            lidar=_tuple(entry, "lidar", where),
            joystick=_tuple(entry, "joystick", where),
            cameras=_tuple(entry, "cameras", where),
            signature=_tuple(entry, "signature", where),
            base_frame=str(entry.get("base_frame", "base_link")),
            lidar_extrinsics=Extrinsics(xyz, rpy),
        )
    synthetic = doc.get("synthetic", {}) or {}
    digest = hashlib.sha256(json.dumps(doc, sort_keys=True).encode()).hexdigest()
    return TopicMap(
        robots=robots,
        people_gt=str(synthetic.get("people_gt", "/sidewalk/people_gt")),
        synthetic_marker=str(synthetic.get("marker", "/sidewalk/synthetic")),
        digest=digest,
    )


def recognise_robot(
    topic_counts: Mapping[str, int], file_name: str, topic_map: TopicMap
) -> tuple[str | None, str]:
    """Which robot recorded a bag: by signature topics with messages, else by SCAND file name.

    Returns ``(robot or None, how)`` where ``how`` explains the decision for messages.
    """
    scores = {
        name: sum(1 for t in robot.signature if topic_counts.get(t, 0) > 0)
        for name, robot in topic_map.robots.items()
    }
    best = max(scores.values(), default=0)
    winners = [name for name, s in scores.items() if s == best]
    if best > 0 and len(winners) == 1:
        return winners[0], f"topics ({best} signature topic(s) of {winners[0]})"
    tokens = file_name.replace("-", "_").split("_")
    by_name = [n for n, r in topic_map.robots.items() if r.file_name_token in tokens]
    if len(by_name) == 1:
        return by_name[0], f"file name token '{topic_map.robots[by_name[0]].file_name_token}'"
    return None, "no signature topic and no robot token in the file name"
