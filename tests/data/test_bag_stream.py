"""The direct message stream yields exactly what rosbags' ``messages()`` yields, in order."""

from __future__ import annotations

import os
import struct
import threading
from contextlib import closing
from pathlib import Path

import pytest
from rosbags.highlevel import AnyReader
from rosbags.rosbag1 import Writer

from server.data.bag_stream import BagStreamError, _message_record, iter_raw
from tests.utils.bags import BASE_NS, TS, odometry, pointcloud, wall_cloud


def tied_bag(path: Path, compression: Writer.CompressionFormat | None) -> Path:
    """Three topics sharing time stamps, one starting late; chunks of about 4 kB."""
    w = Writer(path)
    if compression is not None:
        w.set_compression(compression)
    w.chunk_threshold = 4096
    with w:
        odom = w.add_connection("/odom", "nav_msgs/msg/Odometry", typestore=TS)
        cloud = w.add_connection("/cloud", "sensor_msgs/msg/PointCloud2", typestore=TS)
        late = w.add_connection("/late", "nav_msgs/msg/Odometry", typestore=TS)
        for k in range(120):
            t = BASE_NS + (k // 3) * 10_000_000  # three messages per stamp
            w.write(odom, t, TS.serialize_ros1(odometry(t, k, 0.0, 0.0), "nav_msgs/msg/Odometry"))
            if k % 2 == 0:
                msg = pointcloud(t, wall_cloud(8 + k))
                w.write(cloud, t, TS.serialize_ros1(msg, "sensor_msgs/msg/PointCloud2"))
            if k > 80:
                w.write(late, t, TS.serialize_ros1(odometry(t, -k, 1, 0), "nav_msgs/msg/Odometry"))
    return path


def both(path: Path, topics: list[str], prefetch: int = 4) -> tuple[list, list]:
    with AnyReader([path]) as reader:
        by_topic = {c.topic: c for c in reader.connections}
        conns = [by_topic[t] for t in topics]
        theirs = [(c.id, t, bytes(raw)) for c, t, raw in reader.messages(connections=conns)]
        ours = [
            (cid, t, bytes(raw))
            for cid, t, raw in iter_raw(
                reader.readers[0], [c.id for c in conns], prefetch_chunks=prefetch
            )
        ]
    return theirs, ours


@pytest.mark.parametrize(
    "compression", [None, Writer.CompressionFormat.LZ4, Writer.CompressionFormat.BZ2]
)
@pytest.mark.parametrize("topics", [["/odom", "/cloud", "/late"], ["/late", "/odom"], ["/cloud"]])
@pytest.mark.parametrize("prefetch", [0, 1, 4])  # 0: no reading thread
def test_same_messages_in_the_same_order(
    tmp_path: Path, compression: Writer.CompressionFormat | None, topics: list[str], prefetch: int
) -> None:
    path = tied_bag(tmp_path / "t.bag", compression)
    with AnyReader([path]) as reader:
        assert len(reader.readers[0].chunks) > 5  # messages cross chunk boundaries
    theirs, ours = both(path, topics, prefetch)
    assert len(theirs) >= 39
    assert ours == theirs  # ties broken the same way: by the order the connections are given


def test_real_bag_written_by_ros(real_bag: Path) -> None:
    with AnyReader([real_bag]) as reader:
        topics = [c.topic for c in reader.connections]
    theirs, ours = both(real_bag, topics)
    assert len(theirs) > 6000
    assert ours == theirs


def _record(fields: dict[str, bytes], data: bytes) -> bytes:
    head = b"".join(
        struct.pack("<I", len(k) + 1 + len(v)) + k.encode() + b"=" + v for k, v in fields.items()
    )
    return struct.pack("<I", len(head)) + head + struct.pack("<I", len(data)) + data


class _Bag:  # what _message_record reads of a reader: its path, for messages
    path = Path("x.bag")


def test_connection_record_before_a_message_is_skipped() -> None:
    conn_rec = _record(
        {"conn": struct.pack("<I", 3), "topic": b"/odom", "op": b"\x07"}, b"type=x\nmd5sum=y\n"
    )
    msg = _record(
        {"time": struct.pack("<II", 1, 2), "op": b"\x02", "conn": struct.pack("<I", 3)}, b"PAYLOAD"
    )
    buf = b"junk" + conn_rec + msg
    start, size = _message_record(buf, 4, 3, _Bag(), 0)  # type: ignore[arg-type]
    assert buf[start : start + size] == b"PAYLOAD"
    start, size = _message_record(buf, 4 + len(conn_rec), 3, _Bag(), 0)  # type: ignore[arg-type]
    assert buf[start : start + size] == b"PAYLOAD"


def test_inconsistent_records_are_errors() -> None:
    msg = _record({"op": b"\x02", "conn": struct.pack("<I", 3)}, b"PAYLOAD")
    with pytest.raises(BagStreamError, match="connection 3, the index says 4"):
        _message_record(msg, 0, 4, _Bag(), 0)  # type: ignore[arg-type]
    chunk_info = _record({"op": b"\x06", "conn": struct.pack("<I", 3)}, b"")
    with pytest.raises(BagStreamError, match="found record op 6"):
        _message_record(chunk_info, 0, 3, _Bag(), 0)  # type: ignore[arg-type]
    with pytest.raises(BagStreamError, match="truncated record"):
        _message_record(msg[:-9], 0, 3, _Bag(), 0)  # type: ignore[arg-type]


def test_truncated_file_fails_with_the_chunk_named(tmp_path: Path) -> None:
    path = tied_bag(tmp_path / "t.bag", Writer.CompressionFormat.LZ4)
    with AnyReader([path]) as reader:
        ids = [c.id for c in reader.connections]
        os.truncate(path, path.stat().st_size // 2)  # after the index was read
        with pytest.raises(BagStreamError, match=r"chunk at byte \d+ is truncated"):
            for _ in iter_raw(reader.readers[0], ids):
                pass


def test_closing_early_stops_the_reading_thread(tmp_path: Path) -> None:
    path = tied_bag(tmp_path / "t.bag", None)
    with AnyReader([path]) as reader:
        with closing(
            iter_raw(reader.readers[0], [c.id for c in reader.connections], prefetch_chunks=1)
        ) as stream:
            next(stream)
            assert any(t.name == "bag-chunks" for t in threading.enumerate())
        assert not any(t.name == "bag-chunks" for t in threading.enumerate())
