"""Encode the MCAP records a rosbag2 bag consists of, as ``bytes`` (https://mcap.dev/spec).

Every record is ``opcode (uint8) | length of the body (uint64) | body``, little-endian. Strings are
a uint32 byte length then UTF-8, maps a uint32 byte length then key/value pairs, arrays a uint32
byte length then the elements. The field order and what each writer-chosen field holds (crcs,
empty index groups) follow mcap's Python ``Writer`` 1.6.0, which wrote our bags before, so files
are byte for byte the same as then.

The hot record, Message, is not a function here: :data:`MESSAGE_HEAD` packs its 31-byte head
(opcode, length, channel id, sequence, log time, publish time) and the payload follows as is.
"""

from __future__ import annotations

import struct
import zlib
from typing import Iterable, Mapping, Sequence

MAGIC = b"\x89MCAP0\r\n"

OP_HEADER = 0x01
OP_FOOTER = 0x02
OP_SCHEMA = 0x03
OP_CHANNEL = 0x04
OP_MESSAGE = 0x05
OP_CHUNK = 0x06
OP_MESSAGE_INDEX = 0x07
OP_CHUNK_INDEX = 0x08
OP_ATTACHMENT_INDEX = 0x0A
OP_STATISTICS = 0x0B
OP_METADATA = 0x0C
OP_METADATA_INDEX = 0x0D
OP_SUMMARY_OFFSET = 0x0E
OP_DATA_END = 0x0F

MESSAGE_HEAD = struct.Struct("<BQHIQQ")
"""Opcode 0x05, record length (22 + payload), channel id, sequence, log time, publish time."""
MESSAGE_HEAD_SIZE = MESSAGE_HEAD.size  # 31
MESSAGE_BODY_FIXED = MESSAGE_HEAD_SIZE - 9  # 22: the body before the payload

_RECORD_HEAD = struct.Struct("<BQ")
_U16 = struct.Struct("<H")
_U32 = struct.Struct("<I")
_U64 = struct.Struct("<Q")
_CHUNK_FIXED = struct.Struct("<QQQI")  # start time, end time, uncompressed size, uncompressed crc
_CHUNK_INDEX_FIXED = struct.Struct("<QQQQ")  # start time, end time, chunk offset, chunk length
_ID_OFFSET = struct.Struct("<HQ")
_STATISTICS_FIXED = struct.Struct("<QHIIIIQQ")
_SUMMARY_OFFSET = struct.Struct("<BQBQQ")
_FOOTER_HEAD = struct.Struct("<BQQQ")  # opcode, length 20, summary start, summary offset start
_METADATA_INDEX_FIXED = struct.Struct("<BQQQ")


def record(opcode: int, body: bytes) -> bytes:
    """One record: opcode, body length, body."""
    return _RECORD_HEAD.pack(opcode, len(body)) + body


def string(text: str) -> bytes:
    """A uint32-length-prefixed UTF-8 string."""
    raw = text.encode("utf-8")
    return _U32.pack(len(raw)) + raw


def string_map(items: Mapping[str, str]) -> bytes:
    """A ``Map<string, string>``: byte length of the pairs, then the pairs in mapping order."""
    pairs = b"".join(string(k) + string(v) for k, v in items.items())
    return _U32.pack(len(pairs)) + pairs


def header(profile: str, library: str) -> bytes:
    return record(OP_HEADER, string(profile) + string(library))


def schema(schema_id: int, name: str, encoding: str, data: bytes) -> bytes:
    return record(OP_SCHEMA, _U16.pack(schema_id) + string(name) + string(encoding)
                  + _U32.pack(len(data)) + data)


def channel(channel_id: int, schema_id: int, topic: str, message_encoding: str,
            metadata: Mapping[str, str]) -> bytes:
    return record(OP_CHANNEL, _U16.pack(channel_id) + _U16.pack(schema_id) + string(topic)
                  + string(message_encoding) + string_map(metadata))


def message_index(channel_id: int, flat_entries: Sequence[int]) -> bytes:
    """``flat_entries``: ``[log_time, offset, log_time, offset, ...]`` of the channel's messages
    in the chunk (offsets into the chunk's uncompressed records)."""
    entries = struct.pack(f"<{len(flat_entries)}Q", *flat_entries)
    return record(OP_MESSAGE_INDEX, _U16.pack(channel_id) + _U32.pack(len(entries)) + entries)


def chunk_head(start_ns: int, end_ns: int, records: bytes | bytearray, compression: str,
               compressed_size: int) -> bytes:
    """Everything of a Chunk record before its (compressed) records; crc32 of the uncompressed
    records is computed here. The full record is ``chunk_head(...) + compressed``."""
    fixed = _CHUNK_FIXED.pack(start_ns, end_ns, len(records), zlib.crc32(records))
    body_head = fixed + string(compression) + _U64.pack(compressed_size)
    return _RECORD_HEAD.pack(OP_CHUNK, len(body_head) + compressed_size) + body_head


def chunk_index(start_ns: int, end_ns: int, chunk_offset: int, chunk_length: int,
                message_index_offsets: Iterable[tuple[int, int]], message_index_length: int,
                compression: str, compressed_size: int, uncompressed_size: int) -> bytes:
    offsets = b"".join(_ID_OFFSET.pack(cid, off) for cid, off in message_index_offsets)
    return record(OP_CHUNK_INDEX,
                  _CHUNK_INDEX_FIXED.pack(start_ns, end_ns, chunk_offset, chunk_length)
                  + _U32.pack(len(offsets)) + offsets + _U64.pack(message_index_length)
                  + string(compression) + _U64.pack(compressed_size)
                  + _U64.pack(uncompressed_size))


def metadata(name: str, items: Mapping[str, str]) -> bytes:
    return record(OP_METADATA, string(name) + string_map(items))


def metadata_index(offset: int, length: int, name: str) -> bytes:
    name_raw = string(name)
    return _METADATA_INDEX_FIXED.pack(OP_METADATA_INDEX, 16 + len(name_raw), offset, length) + name_raw


def statistics(message_count: int, schema_count: int, channel_count: int, attachment_count: int,
               metadata_count: int, chunk_count: int, start_ns: int, end_ns: int,
               channel_message_counts: Mapping[int, int]) -> bytes:
    counts = b"".join(_ID_OFFSET.pack(cid, n) for cid, n in channel_message_counts.items())
    return record(OP_STATISTICS,
                  _STATISTICS_FIXED.pack(message_count, schema_count, channel_count,
                                         attachment_count, metadata_count, chunk_count,
                                         start_ns, end_ns)
                  + _U32.pack(len(counts)) + counts)


def summary_offset(group_opcode: int, group_start: int, group_length: int) -> bytes:
    return _SUMMARY_OFFSET.pack(OP_SUMMARY_OFFSET, 17, group_opcode, group_start, group_length)


def data_end(data_section_crc: int = 0) -> bytes:
    """DataEnd; crc 0 means "not computed" (mcap's Python writer default, as before)."""
    return record(OP_DATA_END, _U32.pack(data_section_crc))


def footer(summary_start: int, summary_offset_start: int, summary: bytes) -> bytes:
    """Footer whose crc covers the summary section and the footer's fields before the crc."""
    head = _FOOTER_HEAD.pack(OP_FOOTER, 20, summary_start, summary_offset_start)
    return head + _U32.pack(zlib.crc32(head, zlib.crc32(summary)))
