"""Camera frames by time: ingestion indexes each camera topic (stamps in bag time, the index
of a stamp is the message's position on its topic); this reads the frame back from the bag
without scanning it, through the bag's own time index."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
from rosbags.highlevel import AnyReader

from server.data.bag_arrays import BagArrays


@dataclass(frozen=True)
class CameraFrame:
    """One compressed image as recorded."""

    topic: str
    t_ns: int  # bag time of the message
    position: int  # index of the message on its topic
    format: str  # e.g. "jpeg"
    data: bytes


def nearest_frame(arrays: BagArrays, bag_path: Path, topic: str, t_ns: int) -> CameraFrame:
    """The frame of ``topic`` recorded nearest ``t_ns`` (bag time)."""
    stamps = arrays.camera_t_ns(topic)
    if stamps.size == 0:
        msg = f"{bag_path}: camera topic {topic} has no frames"
        raise LookupError(msg)
    i = int(np.clip(np.searchsorted(stamps, t_ns), 0, stamps.size - 1))
    if i > 0 and abs(int(stamps[i - 1]) - t_ns) <= abs(int(stamps[i]) - t_ns):
        i -= 1
    t_frame = int(stamps[i])
    with AnyReader([bag_path]) as reader:
        conns = [c for c in reader.connections if c.topic == topic]
        for conn, t, raw in reader.messages(connections=conns, start=t_frame, stop=t_frame + 1):
            msg: Any = reader.deserialize(raw, conn.msgtype)
            return CameraFrame(topic, t, i, str(msg.format), bytes(np.asarray(msg.data)))
    msg = f"{bag_path}: no {topic} message at t={t_frame} ns (was the bag changed after ingest?)"
    raise LookupError(msg)
