"""One sequential, non-seeking pass over an MCAP file, tolerant of truncation.

Records are framed here (opcode, length) and parsed with mcap's record classes, except message
records inside chunks, split with ``struct`` because that is several times faster than one mcap
``Message`` object per record. A file cut at any byte yields every complete chunk before the cut.

Every pass counts the messages of each channel and their first and last log time; it keeps the messages
themselves only of the topics asked for (all by default), and can hand them over chunk by chunk
(``iter_mcap_chunks``), so a pass over a long run holds one chunk's messages at a time.
"""

from __future__ import annotations

import struct
from dataclasses import dataclass, field
from io import BytesIO
from pathlib import Path
from collections.abc import Container, Iterator
from typing import BinaryIO

import numpy as np

from mcap.data_stream import ReadDataStream
from mcap.exceptions import McapError
from mcap.opcode import Opcode
from mcap.records import Channel, Chunk, Footer, Header, Message, Metadata, Schema, Statistics
from mcap.writer import MCAP0_MAGIC

from .errors import EmptyBagError, NotABagError

try:
    import zstandard
except ImportError:  # pragma: no cover - optional, like in mcap itself
    zstandard = None
try:
    import lz4.frame as lz4_frame
except ImportError:  # pragma: no cover
    lz4_frame = None

_U64 = struct.Struct("<Q")
_U32 = struct.Struct("<I")
_U16 = struct.Struct("<H")
_MESSAGE_HEAD = struct.Struct("<HIQQ")  # channel id, sequence, log time, publish time
_OP_SCHEMA, _OP_CHANNEL, _OP_MESSAGE = Opcode.SCHEMA, Opcode.CHANNEL, Opcode.MESSAGE
_OP_MESSAGE_INDEX = Opcode.MESSAGE_INDEX
_RECORDS = {
    Opcode.HEADER: Header, Opcode.FOOTER: Footer, Opcode.SCHEMA: Schema,
    Opcode.CHANNEL: Channel, Opcode.MESSAGE: Message, Opcode.CHUNK: Chunk,
    Opcode.METADATA: Metadata, Opcode.STATISTICS: Statistics,
}


@dataclass
class ChannelMessages:
    """Messages of one channel in file order: parallel lists of times and payloads."""

    log_times: list[int] = field(default_factory=list)
    publish_times: list[int] = field(default_factory=list)
    data: list[bytes] = field(default_factory=list)


@dataclass
class FileScan:
    """Everything one pass over an MCAP file found."""

    header: Header | None = None
    schemas: dict[int, Schema] = field(default_factory=dict)
    channels: dict[int, Channel] = field(default_factory=dict)
    messages: dict[int, ChannelMessages] = field(default_factory=dict)
    metadata: list[Metadata] = field(default_factory=list)
    statistics: Statistics | None = None
    complete: bool = False
    error: str = ""
    counts: dict[int, int] = field(default_factory=dict)  # channel id -> messages, kept or not
    first_log: dict[int, int] = field(default_factory=dict)
    last_log: dict[int, int] = field(default_factory=dict)
    topics: Container[str] | None = None  # the topics whose messages are kept (None: all)
    kept: set[int] = field(default_factory=set)  # their channel ids (known once their Channel record is read)

    def add_channel(self, channel: Channel) -> None:
        self.channels.setdefault(channel.id, channel)
        if self.topics is None or channel.topic in self.topics:
            self.kept.add(channel.id)

    def count(self, channel_id: int, log_time: int) -> None:
        n = self.counts.get(channel_id, 0)
        self.counts[channel_id] = n + 1
        if n == 0:
            self.first_log[channel_id] = self.last_log[channel_id] = log_time
        else:
            if log_time < self.first_log[channel_id]:
                self.first_log[channel_id] = log_time
            if log_time > self.last_log[channel_id]:
                self.last_log[channel_id] = log_time


def _decompress(chunk: Chunk) -> bytes:
    if chunk.compression == "":
        data = chunk.data
    elif chunk.compression == "zstd" and zstandard is not None:
        data = zstandard.ZstdDecompressor().decompress(
            chunk.data, max_output_size=chunk.uncompressed_size
        )
    elif chunk.compression == "lz4" and lz4_frame is not None:
        data = lz4_frame.decompress(chunk.data)
    else:
        raise McapError(f"unsupported chunk compression {chunk.compression!r}")
    if len(data) != chunk.uncompressed_size:
        raise McapError("chunk shorter than announced")
    return data


def _split_chunk(buf: bytes, scan: FileScan) -> None:
    pos, end = 0, len(buf)
    unpack_len, unpack_head = _U64.unpack_from, _MESSAGE_HEAD.unpack_from
    messages, kept, counts = scan.messages, scan.kept, scan.counts
    first, last = scan.first_log, scan.last_log
    while pos < end:
        op = buf[pos]
        start = pos + 9
        stop = start + unpack_len(buf, pos + 1)[0]
        if stop > end:
            raise McapError("record runs past the end of its chunk")
        if op == _OP_MESSAGE:
            channel_id, _seq, log_time, publish_time = unpack_head(buf, start)
            n = counts.get(channel_id, 0)
            counts[channel_id] = n + 1
            if n == 0:
                first[channel_id] = last[channel_id] = log_time
            elif log_time > last[channel_id]:
                last[channel_id] = log_time
            elif log_time < first[channel_id]:
                first[channel_id] = log_time
            if channel_id in kept:
                per = messages.get(channel_id)
                if per is None:
                    per = messages[channel_id] = ChannelMessages()
                per.log_times.append(log_time)
                per.publish_times.append(publish_time)
                per.data.append(buf[start + 22 : stop])
        elif op == _OP_SCHEMA:
            schema = Schema.read(ReadDataStream(BytesIO(buf[start:stop])))
            scan.schemas[schema.id] = schema
        elif op == _OP_CHANNEL:
            channel = Channel.read(ReadDataStream(BytesIO(buf[start:stop])))
            scan.channels.pop(channel.id, None)
            scan.add_channel(channel)
        pos = stop


def _take_indexed(buf: bytes, indexes: dict[int, bytes], scan: FileScan) -> bool:
    """Read a chunk's messages through its Message Index records (offsets of each channel's messages), without a
    Python step per record: False, and nothing taken, unless the indexed messages are all the chunk holds (no
    Schema or Channel record inside) and belong to known channels."""
    if not indexes or not set(indexes) <= set(scan.channels):
        return False
    raw = np.frombuffer(buf, dtype=np.uint8)
    offsets = {cid: np.frombuffer(body, dtype="<u8", count=_U32.unpack_from(body, 2)[0] // 8,
                                  offset=6).reshape(-1, 2)[:, 1].astype(np.int64) for cid, body in indexes.items()}
    every = np.sort(np.concatenate(list(offsets.values())))
    if every.size == 0 or every[-1] + _MESSAGE_HEAD.size + 9 > raw.size or np.any(raw[every] != _OP_MESSAGE):
        return False
    ends = every + 9 + _gather_u64(raw, every + 1).astype(np.int64)
    if every[0] != 0 or ends[-1] != raw.size or np.any(every[1:] != ends[:-1]):  # the messages tile the chunk
        return False
    for cid, at in offsets.items():
        at = np.sort(at)
        log_times = _gather_u64(raw, at + 15)
        n = scan.counts.get(cid, 0)
        first, last = int(log_times.min()), int(log_times.max())
        scan.counts[cid] = n + at.size
        scan.first_log[cid] = first if n == 0 else min(first, scan.first_log[cid])
        scan.last_log[cid] = last if n == 0 else max(last, scan.last_log[cid])
        if cid in scan.kept:
            per = scan.messages.get(cid)
            if per is None:
                per = scan.messages[cid] = ChannelMessages()
            ends = at + 9 + _gather_u64(raw, at + 1).astype(np.int64)
            per.log_times += log_times.tolist()
            per.publish_times += _gather_u64(raw, at + 23).tolist()
            per.data += [buf[a:b] for a, b in zip((at + 31).tolist(), ends.tolist())]
    return True


def _gather_u64(raw: np.ndarray, at: np.ndarray) -> np.ndarray:
    """The little-endian uint64 at each byte offset ``at`` of ``raw``."""
    return raw[at[:, None] + np.arange(8)].view("<u8").ravel()


def _read_records(stream: BinaryIO, scan: FileScan, path: Path, size: int) -> Iterator[None]:
    """Walk the top-level records, yielding after each chunk or message record. A chunk is read through the
    Message Index records that follow it when they cover it (_take_indexed), else record by record; summary
    indexes are skipped by length: parsing them (as mcap's StreamReader does) costs more than reading the
    messages."""
    magic = stream.read(len(MCAP0_MAGIC))
    if magic != MCAP0_MAGIC:
        raise NotABagError(f"not an MCAP file (bad magic): {path}")
    pending: bytes | None = None  # the last chunk's records, read once its message indexes are known
    indexes: dict[int, bytes] = {}
    while True:
        try:
            head = stream.read(9)
            if len(head) < 9:
                raise McapError("file ends inside a record header")
            opcode, length = head[0], _U64.unpack_from(head, 1)[0]
            if length > size - stream.tell():  # cut short (or garbage): do not allocate it
                raise McapError(f"file ends inside a record (opcode {opcode:#04x})")
            body = stream.read(length)
            if len(body) < length:
                raise McapError(f"file ends inside a record (opcode {opcode:#04x})")
        except McapError:
            if pending is not None:  # a complete chunk whose indexes were cut off
                _split_chunk(pending, scan)
                yield
            raise
        if pending is not None:
            if opcode == _OP_MESSAGE_INDEX and length >= 6:
                indexes[_U16.unpack_from(body)[0]] = body
                continue
            if not _take_indexed(pending, indexes, scan):
                _split_chunk(pending, scan)
            pending = None
            yield
        reader = _RECORDS.get(opcode)
        if reader is None:
            continue
        record = reader.read(ReadDataStream(BytesIO(body)))
        if isinstance(record, Chunk):
            pending, indexes = _decompress(record), {}
        elif isinstance(record, Message):  # unchunked files
            scan.count(record.channel_id, record.log_time)
            if record.channel_id in scan.kept:
                per = scan.messages.setdefault(record.channel_id, ChannelMessages())
                per.log_times.append(record.log_time)
                per.publish_times.append(record.publish_time)
                per.data.append(record.data)
            yield
        elif isinstance(record, Schema):
            scan.schemas.setdefault(record.id, record)
        elif isinstance(record, Channel):
            scan.add_channel(record)
        elif isinstance(record, Metadata):
            scan.metadata.append(record)
        elif isinstance(record, Statistics):
            scan.statistics = record
        elif isinstance(record, Header):
            scan.header = record
        elif isinstance(record, Footer):
            if stream.read(len(MCAP0_MAGIC)) != MCAP0_MAGIC:
                raise McapError("bad or missing closing magic")
            scan.complete = True
            return


def _scan(path: Path, scan: FileScan) -> Iterator[None]:
    if path.stat().st_size == 0:
        raise EmptyBagError(f"empty file: {path}")
    with open(path, "rb") as stream:
        try:
            yield from _read_records(stream, scan, path, path.stat().st_size)
        except (McapError, struct.error, ValueError, UnicodeDecodeError, EOFError) as exc:
            # the opening magic was valid: an MCAP file cut short (or damaged after that point)
            scan.complete, scan.error = False, str(exc) or type(exc).__name__


def scan_mcap(path: Path, topics: Container[str] | None = None) -> FileScan:
    """Read ``path`` once; raise NotABagError/EmptyBagError for foreign or empty files and
    return a scan with ``complete=False`` (and ``error`` set) when the file ends early.

    ``topics``: keep the messages of these topics only (None: every topic; an empty set: none, for the counts
    and times alone)."""
    scan = FileScan(topics=topics)
    for _ in _scan(path, scan):
        pass
    return scan


def iter_mcap_chunks(path: Path, topics: Container[str]) -> Iterator[dict[int, ChannelMessages]]:
    """The messages of ``topics`` in ``path``, one chunk's at a time ({channel id: messages}), as scan_mcap reads
    them (a file cut short gives its complete chunks)."""
    scan = FileScan(topics=topics)
    for _ in _scan(path, scan):
        if scan.messages:
            yield scan.messages
            scan.messages = {}


def iter_mcap_topic_chunks(path: Path, topics: Container[str]) -> Iterator[dict[str, ChannelMessages]]:
    """As iter_mcap_chunks, keyed by topic name: one chunk's messages of ``topics`` at a time."""
    scan = FileScan(topics=topics)
    for _ in _scan(path, scan):
        if scan.messages:
            by_topic: dict[str, ChannelMessages] = {}
            for cid, part in scan.messages.items():
                into = by_topic.setdefault(scan.channels[cid].topic, part)
                if into is part:
                    continue
                into.log_times += part.log_times
                into.publish_times += part.publish_times
                into.data += part.data
            yield by_topic
            scan.messages = {}
