"""An MCAP file's counts, times, channels, schemas and metadata from its summary section, without reading a chunk.

The footer (the last 37 bytes) points to the summary; its crc, when non-zero, covers the summary and the footer's
fields before the crc. The summary's Statistics record holds every channel's message count
(``channel_message_counts``) and the first and last log time; its Metadata Index records point to the metadata
records in the data section, which are read there. A summary that is missing (a file cut short: recorder killed,
disk full) or damaged (bad crc, records that do not add up) is not used: ``read_summary`` says why, and the reader
counts in one streaming pass instead (``_mcapscan``).
"""

from __future__ import annotations

import struct
import zlib
from io import BytesIO
from pathlib import Path
from typing import BinaryIO

from mcap.data_stream import ReadDataStream
from mcap.exceptions import McapError
from mcap.opcode import Opcode
from mcap.records import Channel, ChunkIndex, Header, Metadata, MetadataIndex, Schema, Statistics
from mcap.writer import MCAP0_MAGIC

from ._mcapscan import FileScan

_RECORD_HEAD = struct.Struct("<BQ")
_FOOTER = struct.Struct("<BQQQI")  # opcode, length 20, summary start, summary offset start, summary crc
_FOOTER_CRC_COVERS = _FOOTER.size - 4  # the footer's bytes before its crc
_TAIL = _FOOTER.size + len(MCAP0_MAGIC)
_SUMMARY_RECORDS: dict[int, type[Schema | Channel | Statistics | ChunkIndex | MetadataIndex]] = {
    Opcode.SCHEMA: Schema, Opcode.CHANNEL: Channel, Opcode.STATISTICS: Statistics,
    Opcode.CHUNK_INDEX: ChunkIndex, Opcode.METADATA_INDEX: MetadataIndex,
}


class SummaryUnusable(Exception):
    """The summary is missing or does not hold together; the message says which."""


def _records(data: bytes) -> list[object]:
    """The records of a summary section (known opcodes parsed, others skipped by length)."""
    out: list[object] = []
    pos = 0
    while pos < len(data):
        if pos + _RECORD_HEAD.size > len(data):
            raise SummaryUnusable("summary ends inside a record header")
        opcode, length = _RECORD_HEAD.unpack_from(data, pos)
        start, pos = pos + _RECORD_HEAD.size, pos + _RECORD_HEAD.size + length
        if pos > len(data):
            raise SummaryUnusable(f"summary record (opcode {opcode:#04x}) runs past the summary")
        reader = _SUMMARY_RECORDS.get(opcode)
        if reader is not None:
            out.append(reader.read(ReadDataStream(BytesIO(data[start:pos]))))
    return out


def _read_header(stream: BinaryIO, path: Path) -> Header:
    head = stream.read(len(MCAP0_MAGIC) + _RECORD_HEAD.size)
    if head[:len(MCAP0_MAGIC)] != MCAP0_MAGIC:
        raise SummaryUnusable(f"not an MCAP file (bad magic): {path}")
    opcode, length = _RECORD_HEAD.unpack_from(head, len(MCAP0_MAGIC))
    if opcode != Opcode.HEADER:
        raise SummaryUnusable("the first record is no Header")
    return Header.read(ReadDataStream(BytesIO(stream.read(length))))


def _summary_scan(path: Path) -> FileScan:
    size = path.stat().st_size
    with open(path, "rb") as stream:
        header = _read_header(stream, path)
        if size < len(MCAP0_MAGIC) + _TAIL:
            raise SummaryUnusable("no footer (file too short)")
        stream.seek(size - _TAIL)
        tail = stream.read(_TAIL)
        if tail[_FOOTER.size:] != MCAP0_MAGIC:
            raise SummaryUnusable("no closing magic (file cut short)")
        opcode, length, summary_start, _offsets_start, crc = _FOOTER.unpack_from(tail)
        if opcode != Opcode.FOOTER or length != _FOOTER.size - _RECORD_HEAD.size:
            raise SummaryUnusable("no footer record before the closing magic")
        footer_at = size - _TAIL
        if summary_start == 0:
            raise SummaryUnusable("the footer points to no summary")
        if not len(MCAP0_MAGIC) < summary_start <= footer_at:
            raise SummaryUnusable(f"the footer's summary start {summary_start} is outside the file")
        stream.seek(summary_start)
        data = stream.read(footer_at - summary_start)
        if crc and zlib.crc32(tail[:_FOOTER_CRC_COVERS], zlib.crc32(data)) != crc:
            raise SummaryUnusable("summary crc mismatch")
        scan = FileScan(header=header, topics=())
        chunks = 0
        indexes: list[MetadataIndex] = []
        for record in _records(data):
            if isinstance(record, Schema):
                scan.schemas.setdefault(record.id, record)
            elif isinstance(record, Channel):
                scan.add_channel(record)
            elif isinstance(record, Statistics):
                if scan.statistics is not None:
                    raise SummaryUnusable("two Statistics records")
                scan.statistics = record
            elif isinstance(record, ChunkIndex):
                chunks += 1
            elif isinstance(record, MetadataIndex):
                indexes.append(record)
        stats = scan.statistics
        if stats is None:
            raise SummaryUnusable("no Statistics record")
        counts = dict(stats.channel_message_counts)
        if sum(counts.values()) != stats.message_count:
            raise SummaryUnusable("channel message counts do not add up to the message count")
        if not set(counts) <= set(scan.channels) or stats.channel_count != len(scan.channels):
            raise SummaryUnusable("message counts of channels the summary does not hold")
        if stats.chunk_count != chunks or stats.metadata_count != len(indexes):
            raise SummaryUnusable("chunk or metadata count differs from the summary's indexes")
        if stats.message_count and stats.message_start_time > stats.message_end_time:
            raise SummaryUnusable("message start time after end time")
        for index in indexes:
            scan.metadata.append(_metadata_at(stream, index, summary_start))
    for cid, n in counts.items():
        if n:
            scan.counts[cid] = n
            scan.first_log[cid], scan.last_log[cid] = stats.message_start_time, stats.message_end_time
    scan.complete = True
    return scan


def _metadata_at(stream: BinaryIO, index: MetadataIndex, data_end: int) -> Metadata:
    if not 0 < index.offset < data_end or index.offset + index.length > data_end:
        raise SummaryUnusable(f"metadata index {index.name!r} points outside the data section")
    stream.seek(index.offset)
    record = stream.read(index.length)
    opcode, length = _RECORD_HEAD.unpack_from(record) if len(record) >= _RECORD_HEAD.size else (0, 0)
    if opcode != Opcode.METADATA or _RECORD_HEAD.size + length != index.length:
        raise SummaryUnusable(f"metadata index {index.name!r} does not point to a Metadata record")
    metadata = Metadata.read(ReadDataStream(BytesIO(record[_RECORD_HEAD.size:])))
    if metadata.name != index.name:
        raise SummaryUnusable(f"metadata index {index.name!r} points to record {metadata.name!r}")
    return metadata


def read_summary(path: Path) -> tuple[FileScan | None, str]:
    """``(scan, "")``: the file's channels, schemas, metadata records and per-channel message counts from its
    summary (first and last log time: the file's, for every channel), or ``(None, why)`` when the summary is
    missing or damaged. No chunk is read."""
    try:
        return _summary_scan(path), ""
    except SummaryUnusable as exc:
        return None, str(exc)
    except (McapError, struct.error, ValueError, UnicodeDecodeError, EOFError, KeyError) as exc:
        return None, f"unreadable summary: {exc or type(exc).__name__}"
