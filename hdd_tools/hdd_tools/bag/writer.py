"""Write rosbag2-compatible (Jazzy, metadata v9) MCAP bags without ROS.

Layout: ``<bag_dir>/<basename>_0.mcap`` plus ``<bag_dir>/metadata.yaml``, with the MCAP records
rosbag2's mcap storage plugin writes (profile ``ros2``, ``ros2msg`` schemas, ``cdr`` channels
carrying ``offered_qos_profiles`` and ``topic_type_hash``, chunks with message indexes, a summary
with statistics and chunk indexes, and a final ``rosbag2`` metadata record).

The records are encoded here (:mod:`.mcap_records`), not by mcap's ``Writer``: its ``add_message``
costs ~9 us (a ``Message`` object, a field-by-field record builder, statistics per message), too
much for the recorder's ~100,000 messages/s next to the servo loop. :meth:`BagWriter.write` packs
the 31-byte message head with one ``struct`` call, appends head and payload to the open chunk's
``bytearray`` and the (log time, offset) pair to its channel's index list, < 1 us. Chunk times,
message indexes, counts and crc32 are worked out once per chunk when it is closed. The file is
byte for byte what mcap's Python ``Writer`` 1.6.0 wrote for the same calls (the tests read it back
with mcap's, rosbags' and our readers). A complete chunk is written and flushed to the OS when it is
closed, so a killed recorder loses at most the chunk in progress.

A full filesystem (ENOSPC, EDQUOT, EFBIG) raises :class:`BagDiskFullError`, one line naming the file and
the space left, after the file is cut back to its last complete record: a chunk that did not fit is dropped
(its messages counted in ``lost_messages``), which frees the space it took, and the space held in reserve
since the bag was opened (RESERVE_BYTES, a file beside it) is given back, so that what closes the bag fits:
``close()`` then writes the last chunk, the summary and metadata.yaml, in that order, and raises
BagDiskFullError if some of it still did not fit (the reader recovers every complete chunk of a bag left
without its summary).
"""

from __future__ import annotations

import os
from pathlib import Path
from types import TracebackType
from typing import Any, Callable, Iterable, Mapping, Sequence

from mcap.exceptions import UnsupportedCompressionError
from mcap.well_known import MessageEncoding, Profile, SchemaEncoding
from mcap.writer import LIBRARY_IDENTIFIER

from . import mcap_records as rec
from .errors import BagDiskFullError, BagError, BagExistsError
from .metadata import TopicRecord, build_metadata, dump_metadata, dump_qos_profiles
from .msgdefs import message_definition
from .space import disk_full_message, is_disk_full
from .typehash import type_hash as compute_type_hash

DEFAULT_CHUNK_SIZE = 768 * 1024
"""Chunk size in bytes: mcap's C++ ``DefaultChunkSize`` (1024 * 768), which rosbag2's mcap plugin
uses unless a storage preset says otherwise.

An MCAP message record costs 31 bytes plus the CDR payload. One loop sample of our four topics is
Measurement 36 + VcmCommand 52 (68 with two u_inputs) + PlantState 84 + ControllerState ~228 (RISE-NN, 11 weights) bytes
of payload, about 520 bytes recorded, so a chunk holds about 1500 samples (~2400 PD samples).
A crash therefore loses at most that many samples: the reader recovers every complete chunk.
"""

RESERVE_BYTES = 256 * 1024
"""Disk space held from the start (``.space_reserve`` in the bag directory) and given back when the disk
fills up or the bag closes: room for the summary (about 80 bytes per chunk: 3000 chunks, a 2 GiB bag) and
metadata.yaml."""
RESERVE_NAME = ".space_reserve"

_COMPRESSION = {None: "", "": "", "zstd": "zstd", "lz4": "lz4"}
_MESSAGE_HEAD = rec.MESSAGE_HEAD.pack
_MESSAGE_BODY_FIXED = rec.MESSAGE_BODY_FIXED
_OP_MESSAGE = rec.OP_MESSAGE


def _compressor(compression: str) -> Callable[[bytearray], bytes] | None:
    """The chunk compressor of mcap's Writer for that name (zstd level 3, lz4 frame), None for
    uncompressed chunks; UnsupportedCompressionError when its package is missing (as before)."""
    if compression == "zstd":
        try:
            import zstandard
        except ImportError:
            raise UnsupportedCompressionError("zstandard") from None
        return zstandard.compress
    if compression == "lz4":
        try:
            import lz4.frame
        except ImportError:
            raise UnsupportedCompressionError("lz4") from None
        return lz4.frame.compress
    return None


class BagWriter:
    """Context manager writing one MCAP bag; ``__exit__`` (or :meth:`close`) finalises it.

    Parameters
    ----------
    bag_dir : path of the bag directory; it must not exist or must be empty.
    chunk_size : bytes of records per chunk before the chunk is closed (see DEFAULT_CHUNK_SIZE).
    compression : None, ``"zstd"`` or ``"lz4"`` (chunk compression inside the MCAP file).
    msg_search_paths : extra roots to find .msg files when ``add_topic`` gets no schema text.
    """

    def __init__(
        self,
        bag_dir: str | os.PathLike[str],
        chunk_size: int = DEFAULT_CHUNK_SIZE,
        compression: str | None = None,
        msg_search_paths: Sequence[str | os.PathLike[str]] = (),
    ) -> None:
        self.bag_dir = Path(bag_dir)
        if self.bag_dir.exists() and (not self.bag_dir.is_dir() or any(self.bag_dir.iterdir())):
            raise BagExistsError(
                f"bag directory already exists and is not empty, refusing to overwrite: "
                f"{self.bag_dir}"
            )
        if compression not in _COMPRESSION:
            raise ValueError(f"unsupported compression {compression!r} (use None, zstd, lz4)")
        self._compression = _COMPRESSION[compression]
        self._compress = _compressor(self._compression)
        self.bag_dir.mkdir(parents=True, exist_ok=True)
        self.file_name = f"{self.bag_dir.resolve().name}_0.mcap"
        self.mcap_path = self.bag_dir / self.file_name
        self._msg_search_paths = list(msg_search_paths)
        self._chunk_size = chunk_size
        self._schemas: dict[str, int] = {}
        self._channels: dict[str, int] = {}
        self._topics: dict[str, TopicRecord] = {}
        self._custom_data: dict[str, str] = {}
        # the open chunk: its records, and per channel [log_time, offset, log_time, offset, ...]
        self._chunk = bytearray()
        self._index: dict[int, list[int]] = {}
        self._hot: dict[str, tuple[int, list[int]]] = {}  # topic -> (channel id, its index list)
        # what the summary needs, collected as records are written
        self._schema_records: list[bytes] = []
        self._channel_records: list[bytes] = []
        self._chunk_indexes: list[bytes] = []
        self._metadata_indexes: list[bytes] = []
        self._counts: dict[int, int] = {}  # messages in closed chunks, channels in first-message order
        self._start_ns: int | None = None  # log-time range of the closed chunks
        self._end_ns: int | None = None
        self._closed = False
        self.disk_full = False  # a write failed for want of space (BagDiskFullError)
        self.lost_messages = 0  # messages of chunks that did not fit
        # Unbuffered: chunks are written whole, and a write that fails for want of space is cut back exactly.
        self._stream = open(self.mcap_path, "wb", buffering=0)
        self._reserve = self.bag_dir / RESERVE_NAME
        self._hold_reserve()
        self._offset = 0  # bytes written to the file
        # library string unchanged: the file is still mcap-python 1.6.0's layout, byte for byte
        self._emit(rec.MAGIC, rec.header(Profile.ROS2, f"hdd_tools.bag; {LIBRARY_IDENTIFIER}"))

    def add_topic(
        self,
        name: str,
        type_name: str,
        qos_profiles: list[dict[str, Any]],
        type_hash: str = "",
        schema_text: str | None = None,
    ) -> None:
        """Register a topic. Without ``schema_text`` the .msg files are looked up; an empty
        ``type_hash`` is computed from the definition. Its schema (once per type) and channel
        records go into the open chunk, as rosbag2 writes them."""
        self._check_open()
        if name in self._topics:
            raise BagError(f"topic {name} already added")
        if schema_text is None:
            schema_text = message_definition(type_name, self._msg_search_paths)
        if not type_hash:
            type_hash = compute_type_hash(type_name, schema_text)
        if type_name not in self._schemas:
            schema_id = len(self._schemas) + 1
            self._schemas[type_name] = schema_id
            self._add_to_chunk(self._schema_records, rec.schema(
                schema_id, type_name, SchemaEncoding.ROS2, schema_text.encode("utf-8")))
        channel_id = len(self._channels) + 1
        self._channels[name] = channel_id
        self._index[channel_id] = []
        self._hot[name] = (channel_id, self._index[channel_id])
        self._add_to_chunk(self._channel_records, rec.channel(
            channel_id, self._schemas[type_name], name, MessageEncoding.CDR,
            {"offered_qos_profiles": dump_qos_profiles(qos_profiles), "topic_type_hash": type_hash},
        ))
        self._topics[name] = TopicRecord(
            name=name, type=type_name, offered_qos_profiles=list(qos_profiles),
            type_description_hash=type_hash,
        )

    def write(self, topic: str, data: bytes, log_time_ns: int, publish_time_ns: int) -> None:
        """Append one serialised (CDR) message; log time = receive time, publish = send time.

        The hot path: one dict look-up, one struct pack, two bytearray and two list appends;
        the chunk is closed (compressed, indexed, written) once it exceeds ``chunk_size`` bytes."""
        try:
            channel_id, index = self._hot[topic]  # emptied by close()
        except KeyError:
            self._check_open()
            raise BagError(f"unknown topic {topic}: call add_topic first") from None
        head = _MESSAGE_HEAD(_OP_MESSAGE, _MESSAGE_BODY_FIXED + len(data), channel_id, 0,
                             log_time_ns, publish_time_ns)
        chunk = self._chunk
        offset = len(chunk)
        chunk += head
        try:
            chunk += data
        except TypeError:  # not bytes-like: leave the chunk as it was
            del chunk[offset:]
            raise
        index.append(log_time_ns)
        index.append(offset)
        if len(chunk) > self._chunk_size:
            self._close_chunk()

    def set_custom_data(self, key: str, value: str) -> None:
        """Set one ``custom_data`` entry of metadata.yaml (as ``--custom-data KEY=VALUE``)."""
        self._check_open()
        self._custom_data[str(key)] = str(value)

    def add_metadata(self, name: str, data: Mapping[str, str]) -> None:
        """Write an MCAP Metadata record now; unlike custom_data it survives a crash."""
        self._check_open()
        self._write_metadata(name, {str(k): str(v) for k, v in data.items()})

    def flush(self) -> None:
        """Close the chunk in progress and flush it to disk (bounds what a crash loses)."""
        self._check_open()
        self._close_chunk()

    @property
    def message_count(self) -> int:
        """Messages written so far."""
        return sum(self._counts.values()) + sum(len(i) for i in self._index.values()) // 2

    def metadata_document(self) -> dict[str, Any]:
        """The metadata.yaml document as it would be written now."""
        for topic, channel_id in self._channels.items():
            self._topics[topic].message_count = (
                self._counts.get(channel_id, 0) + len(self._index[channel_id]) // 2)
        start, end = self._time_range(self._start_ns, self._end_ns, self._index.values())
        start = start or 0
        duration = (end - start) if end is not None else 0
        return build_metadata(
            self.file_name, list(self._topics.values()), start, duration, self._custom_data
        )

    def close(self) -> None:
        """Finalise: ``rosbag2`` metadata record, last chunk, DataEnd, summary (schemas, channels,
        statistics, chunk and metadata indexes, summary offsets), footer, then metadata.yaml.
        (The metadata record precedes the last chunk, as with mcap's Writer and rosbag2.)"""
        if self._closed:
            return
        self._closed = True
        self._hot.clear()  # write() now raises
        text = dump_metadata(self.metadata_document())
        full: BagDiskFullError | None = None
        try:
            self._write_metadata("rosbag2", {"serialized_metadata": text})
            self._close_chunk()  # each step only if the one before fitted
            self._write_summary()
        except BagDiskFullError as exc:
            full = exc
            text = dump_metadata(self.metadata_document())  # what the file holds
        finally:
            self._stream.close()
            self._release_reserve()
        metadata = self.bag_dir / "metadata.yaml"
        try:
            metadata.write_text(text, encoding="utf-8")
        except OSError as exc:
            if not is_disk_full(exc):
                raise
            metadata.unlink(missing_ok=True)
            full = full or BagDiskFullError(disk_full_message(metadata, "metadata.yaml"))
        if full is not None:
            raise full

    # -- disk space --------------------------------------------------------------------------

    def _hold_reserve(self) -> None:
        try:
            fd = os.open(self._reserve, os.O_CREAT | os.O_WRONLY | os.O_TRUNC, 0o644)
        except OSError:
            return
        try:
            os.posix_fallocate(fd, 0, RESERVE_BYTES)
        except OSError:  # no room even for that, or no fallocate here: the bag has no reserve
            os.close(fd)
            self._reserve.unlink(missing_ok=True)
            return
        os.close(fd)

    def _release_reserve(self) -> None:
        try:
            self._reserve.unlink(missing_ok=True)
        except OSError:
            pass

    # -- records ---------------------------------------------------------------------------

    def _emit(self, *records: bytes | bytearray) -> None:
        """Append records to the file and advance the offset; all of them or, for want of space, none (the file cut
        back to where it was, BagDiskFullError)."""
        start = self._offset
        try:
            for record in records:
                done, size = 0, len(record)
                with memoryview(record) as whole:  # released even on error: the chunk's bytearray is reused
                    while done < size:
                        with whole[done:] as rest:
                            done += self._stream.write(rest)
                self._offset += size
        except OSError as exc:
            if not is_disk_full(exc):
                raise
            self.disk_full = True
            self._offset = start
            try:
                os.ftruncate(self._stream.fileno(), start)
                self._stream.seek(start)
            except OSError:
                pass  # the reader still stops at the last complete record
            message = disk_full_message(self.mcap_path)  # the space left before the reserve comes back
            self._release_reserve()
            raise BagDiskFullError(message) from None

    def _add_to_chunk(self, summary_records: list[bytes], record: bytes) -> None:
        """A schema or channel record: into the open chunk, and remembered for the summary."""
        summary_records.append(record)
        self._chunk += record
        if len(self._chunk) > self._chunk_size:
            self._close_chunk()

    def _write_metadata(self, name: str, data: dict[str, str]) -> None:
        record = rec.metadata(name, data)
        index = rec.metadata_index(self._offset, len(record), name)
        self._emit(record)
        self._metadata_indexes.append(index)

    @staticmethod
    def _time_range(start: int | None, end: int | None,
                    indexes: Iterable[list[int]]) -> tuple[int | None, int | None]:
        """Extend the log-time range ``start``..``end`` (None: empty) by the index lists."""
        for index in indexes:
            if index:
                times = index[0::2]
                low, high = min(times), max(times)
                start = low if start is None or low < start else start
                end = high if end is None or high > end else end
        return start, end

    def _close_chunk(self) -> None:
        """Write the open chunk (if it holds messages) and its message indexes, flush them, and
        remember its chunk index. Records stay in arrival order, as written (not sorted by time)."""
        used = sorted((index[1], channel_id, index)  # channels in first-message order
                      for channel_id, index in self._index.items() if index)
        if not used:
            return  # schema/channel records only: they wait for the first message, as in mcap
        records = self._chunk
        start, end = self._time_range(None, None, (index for _, _, index in used))
        assert start is not None and end is not None
        compressed = self._compress(records) if self._compress else records
        chunk_offset = self._offset
        head = rec.chunk_head(start, end, records, self._compression, len(compressed))
        chunk_length = len(head) + len(compressed)
        message_indexes, index_offsets = [], []
        position = chunk_offset + chunk_length
        for _, channel_id, index in used:
            record = rec.message_index(channel_id, index)
            index_offsets.append((channel_id, position))
            message_indexes.append(record)
            position += len(record)
        try:
            self._emit(head, compressed, *message_indexes)  # unbuffered: a complete chunk survives a killed process
        except BagDiskFullError:
            for _, _, index in used:  # dropped: the space it took is free again for what follows
                self.lost_messages += len(index) // 2
                index.clear()
            records.clear()
            raise
        for _, channel_id, index in used:
            self._counts[channel_id] = self._counts.get(channel_id, 0) + len(index) // 2
            index.clear()
        self._chunk_indexes.append(rec.chunk_index(
            start, end, chunk_offset, chunk_length, index_offsets,
            position - chunk_offset - chunk_length, self._compression, len(compressed), len(records)))
        self._start_ns = start if self._start_ns is None else min(self._start_ns, start)
        self._end_ns = end if self._end_ns is None else max(self._end_ns, end)
        records.clear()

    def _write_summary(self) -> None:
        """DataEnd, the summary section with its offsets, the footer and the closing magic."""
        self._emit(rec.data_end(0))
        summary_start = self._offset
        groups = [
            (rec.OP_SCHEMA, self._schema_records),
            (rec.OP_CHANNEL, self._channel_records),
            (rec.OP_STATISTICS, [rec.statistics(
                sum(self._counts.values()), len(self._schemas), len(self._channels), 0,
                len(self._metadata_indexes), len(self._chunk_indexes),
                self._start_ns or 0, self._end_ns or 0, self._counts)]),
            (rec.OP_CHUNK_INDEX, self._chunk_indexes),
            (rec.OP_ATTACHMENT_INDEX, []),
            (rec.OP_METADATA_INDEX, self._metadata_indexes),
        ]
        parts: list[bytes] = []
        offsets: list[bytes] = []
        position = summary_start
        for opcode, records in groups:
            group = b"".join(records)
            offsets.append(rec.summary_offset(opcode, position, len(group)))
            parts.append(group)
            position += len(group)
        summary = b"".join(parts + offsets)
        self._emit(summary, rec.footer(summary_start, position, summary), rec.MAGIC)

    def _check_open(self) -> None:
        if self._closed:
            raise BagError(f"bag {self.bag_dir} is already closed")

    def __enter__(self) -> BagWriter:
        return self

    def __exit__(
        self,
        exc_type: type[BaseException] | None,
        exc: BaseException | None,
        tb: TracebackType | None,
    ) -> None:
        self.close()
