"""The camera frame nearest a time, for the scenario page (read from the original bag).

Ingestion indexes each camera topic by bag (receive) time; the frame itself is read back from
the bag file through its time index (:mod:`server.data.camera_frames`). Scenario times are
odometry stamps; in SCAND and the synthetic bags the two clocks agree to a few milliseconds,
and the response states the frame's offset from the time asked.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

from sqlalchemy.engine import Engine
from sqlmodel import Session

from server.data.bag_arrays import BagArraysError
from server.db.models import Bag, Scenario
from server.viz.scene_payload import SceneError, open_arrays


class CameraError(LookupError):
    """No frame to show; ``reason`` is one of no_camera, unknown_topic, bag_file_missing,
    no_frame (the page shows a placeholder)."""

    def __init__(self, message: str, reason: str, **detail: object) -> None:
        super().__init__(message)
        self.reason = reason
        self.detail = {"reason": reason, **detail}


@dataclass(frozen=True)
class Frame:
    """A compressed image as recorded and where it sits in time."""

    topic: str
    t_ns: int  # bag time of the message
    dt_s: float  # frame time minus the time asked
    media_type: str  # "image/jpeg" | "image/png"
    data: bytes


def _frame(home: Path, bag: Bag, t_ns: int, topic: str | None) -> Frame:
    from server.data.camera_frames import nearest_frame

    try:
        arrays = open_arrays(home / bag.arrays_dir)
    except BagArraysError as exc:
        raise SceneError(str(exc)) from exc
    topics: list[str] = list(arrays.meta.get("cameras", []))
    if not topics:
        msg = (
            f"bag {bag.id} ({bag.file_name}) has no camera topic: none of the robot's camera "
            "topics had messages at ingest"
        )
        raise CameraError(msg, "no_camera", bag_id=bag.id)
    if topic is not None and topic not in topics:
        msg = f"bag {bag.id} has no camera topic {topic} (has: {', '.join(topics)})"
        raise CameraError(msg, "unknown_topic", topics=topics)
    bag_path = Path(bag.source_path)
    if not bag_path.is_file():
        msg = (
            f"camera frames are read from the original bag, and {bag_path} is not there "
            f"(bag {bag.id}; moved or deleted since ingest?)"
        )
        raise CameraError(msg, "bag_file_missing", bag_id=bag.id)
    try:
        frame = nearest_frame(arrays, bag_path, topic or topics[0], t_ns)
    except (LookupError, BagArraysError) as exc:
        raise CameraError(str(exc), "no_frame") from exc
    kind = "png" if "png" in frame.format.lower() else "jpeg"
    return Frame(frame.topic, frame.t_ns, (frame.t_ns - t_ns) * 1e-9, f"image/{kind}", frame.data)


def scenario_frame(
    engine: Engine, home: Path, scenario_id: int, *, dt_s: float = 0.0, topic: str | None = None
) -> Frame:
    """The frame nearest the scenario's t + ``dt_s``."""
    with Session(engine) as session:
        row = session.get(Scenario, scenario_id)
        if row is None:
            msg = f"no scenario with id {scenario_id}"
            raise SceneError(msg)
        bag = session.get(Bag, row.bag_id)
        assert bag is not None
    return _frame(home, bag, row.t_ns + round(dt_s * 1e9), topic)


def bag_frame(
    engine: Engine, home: Path, bag_id: int, *, t_s: float, topic: str | None = None
) -> Frame:
    """The frame nearest ``t_s`` seconds after the bag's first odometry stamp."""
    with Session(engine) as session:
        bag = session.get(Bag, bag_id)
        if bag is None:
            msg = f"no bag with id {bag_id}"
            raise SceneError(msg)
    return _frame(home, bag, bag.t0_ns + round(t_s * 1e9), topic)
