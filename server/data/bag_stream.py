"""The messages of a ROS1 bag opened by rosbags, in rosbags' own order, without its per-message
overhead.

rosbags' ``Reader.messages()`` merges the per-connection indexes with Python-level comparisons,
copies every record through a ``BytesIO`` and parses each record header into a dict: on a bag
of large LiDAR scans that costs as much as ingest's own work. This walks the index that rosbags
built at ``open()`` (so bag validation and its error messages stay rosbags'), yields the
messages in exactly the order ``messages()`` would, and hands out zero-copy views into the
decompressed chunk instead of copies.
"""

from __future__ import annotations

import os
import queue
import struct
import threading
from collections.abc import Generator, Sequence
from operator import itemgetter

from rosbags.rosbag1 import Reader

_U32 = struct.Struct("<I")
OP_MSGDATA = 0x02
OP_CONNECTION = 0x07


class BagStreamError(ValueError):
    """A chunk or record that does not match the bag's index."""


def iter_raw(
    reader: Reader, conn_ids: Sequence[int], *, prefetch_chunks: int = 4
) -> Generator[tuple[int, int, memoryview], None, None]:
    """(connection id, bag time in ns, serialised message) for every message of ``conn_ids``.

    The order is rosbags': a stable sort by bag time of the connections' indexes taken in the
    order given (what its ``heapq.merge`` over time-only comparisons yields). Chunks are read
    and decompressed ``prefetch_chunks`` ahead in a thread (both release the GIL), so that
    work overlaps the consumer's; 0 reads each chunk in the consumer's thread instead. Each
    view points into its decompressed chunk (about 1 MB): a consumer that keeps a message
    keeps that chunk alive, so it copies what it keeps or bounds what it holds. Close the
    generator (``contextlib.closing``) to stop the thread early.
    """
    if reader.bio is None:
        msg = f"{reader.path}: bag is not open"
        raise BagStreamError(msg)
    entries = [
        (e.time, e.chunk_pos, e.offset, cid) for cid in conn_ids for e in reader.indexes[cid]
    ]
    entries.sort(key=itemgetter(0))  # stable, so ties keep rosbags' connection order
    # Chunks in the order first needed; a chunk left and re-entered is read again, as rosbags
    # does (it keeps one chunk).
    visits = [pos for k, (_, pos, _, _) in enumerate(entries) if k == 0 or pos != entries[k - 1][1]]
    chunks = _ChunkReader(reader, visits, prefetch_chunks)
    try:
        chunk_pos_now = -1
        buf = b""
        view = memoryview(buf)
        for t_ns, chunk_pos, offset, cid in entries:
            if chunk_pos != chunk_pos_now:
                buf = chunks.next(chunk_pos)
                view = memoryview(buf)
                chunk_pos_now = chunk_pos
            start, size = _message_record(buf, offset, cid, reader, chunk_pos)
            yield cid, t_ns, view[start : start + size]
    finally:
        chunks.close()


class _ChunkReader:
    """Reads and decompresses ``visits`` in a thread, at most ``depth`` chunks ahead (with
    ``depth`` 0, in the caller's thread when asked)."""

    def __init__(self, reader: Reader, visits: list[int], depth: int) -> None:
        assert reader.bio is not None
        self._reader = reader
        self._fd = reader.bio.fileno()
        self._visits = visits
        self._queue: queue.Queue[tuple[int, bytes | None, BaseException | None]] = queue.Queue(
            maxsize=max(depth, 1)
        )
        self._stop = threading.Event()
        self._thread: threading.Thread | None = None  # None: read each chunk when asked
        if depth > 0:
            self._thread = threading.Thread(target=self._run, name="bag-chunks", daemon=True)
            self._thread.start()

    def _read(self, chunk_pos: int) -> bytes:
        chunk = self._reader.chunks[chunk_pos]
        data = os.pread(self._fd, chunk.datasize, chunk.datapos)
        if len(data) != chunk.datasize:
            msg = (
                f"{self._reader.path}: chunk at byte {chunk_pos} is truncated "
                f"({len(data)} of {chunk.datasize} bytes)"
            )
            raise BagStreamError(msg)
        return chunk.decompressor(data)

    def _run(self) -> None:
        for chunk_pos in self._visits:
            try:
                item: tuple[int, bytes | None, BaseException | None] = (
                    chunk_pos,
                    self._read(chunk_pos),
                    None,
                )
            except BaseException as exc:  # handed to the consumer, which raises it
                item = (chunk_pos, None, exc)
            while not self._stop.is_set():
                try:
                    self._queue.put(item, timeout=0.1)
                    break
                except queue.Full:
                    continue
            if self._stop.is_set() or item[2] is not None:
                return

    def next(self, chunk_pos: int) -> bytes:
        """The next visited chunk, decompressed (it must be ``chunk_pos``)."""
        if self._thread is None:
            return self._read(chunk_pos)
        got, buf, exc = self._queue.get()
        if exc is not None:
            raise exc
        assert got == chunk_pos and buf is not None, (got, chunk_pos)
        return buf

    def close(self) -> None:
        if self._thread is None:
            return
        self._stop.set()
        while True:  # unblock a put in progress
            try:
                self._queue.get_nowait()
            except queue.Empty:
                break
        self._thread.join()


_OP_FIELD = b"\x04\x00\x00\x00op="  # field length 4, then "op=" and one byte
_CONN_FIELD = b"\x09\x00\x00\x00conn="  # field length 9, then "conn=" and a uint32


def _message_record(
    buf: bytes, offset: int, cid: int, reader: Reader, chunk_pos: int
) -> tuple[int, int]:
    """(start, size) of the message data of the record at ``offset``.

    A message record's header holds only ``op``, ``conn`` and ``time``, so two searches find
    them (where the data starts follows from the header length alone, whatever they match);
    anything else (a connection record to skip, an unexpected layout) takes the
    field-by-field walk.
    """
    try:
        (header_len,) = _U32.unpack_from(buf, offset)
        end = offset + 4 + header_len
        at_op = buf.find(_OP_FIELD, offset + 4, end)
        if at_op >= 0 and buf[at_op + 7] == OP_MSGDATA:
            at_conn = buf.find(_CONN_FIELD, offset + 4, end)
            if at_conn >= 0 and _U32.unpack_from(buf, at_conn + 9)[0] == cid:
                (data_len,) = _U32.unpack_from(buf, end)
                if end + 4 + data_len <= len(buf):
                    return end + 4, data_len
    except (struct.error, IndexError):
        pass  # the walk names the problem
    return _walk_record(buf, offset, cid, reader, chunk_pos)


def _walk_record(
    buf: bytes, offset: int, cid: int, reader: Reader, chunk_pos: int
) -> tuple[int, int]:
    """(start, size) of the message data of the record at ``offset``, skipping the connection
    records that rosbag writes into a chunk before a connection's first message."""
    where = f"{reader.path}: chunk at byte {chunk_pos}, record at offset {offset}"
    try:
        while True:
            (header_len,) = _U32.unpack_from(buf, offset)
            p = offset + 4
            end = p + header_len
            op = conn = -1
            while p < end:
                (field_len,) = _U32.unpack_from(buf, p)
                p += 4
                eq = buf.find(b"=", p, p + field_len)
                if eq < 0:
                    msg = f"{where}: header field without '='"
                    raise BagStreamError(msg)
                name = buf[p:eq]
                if name == b"op":
                    op = buf[eq + 1]
                elif name == b"conn":
                    (conn,) = _U32.unpack_from(buf, eq + 1)
                p += field_len
            (data_len,) = _U32.unpack_from(buf, end)
            start = end + 4
            if op != OP_CONNECTION:
                break
            offset = start + data_len
    except struct.error as exc:
        msg = f"{where}: truncated record ({exc})"
        raise BagStreamError(msg) from None
    if op != OP_MSGDATA:
        msg = f"{where}: expected message data, found record op {op}"
        raise BagStreamError(msg)
    if conn != cid:
        msg = f"{where}: message of connection {conn}, the index says {cid}"
        raise BagStreamError(msg)
    if start + data_len > len(buf):
        msg = f"{where}: message data runs past the end of the chunk"
        raise BagStreamError(msg)
    return start, data_len
