"""Write rosbag2-compatible (Jazzy, metadata v9) MCAP bags without ROS.

Layout: ``<bag_dir>/<basename>_0.mcap`` plus ``<bag_dir>/metadata.yaml``, with the MCAP records
rosbag2's mcap storage plugin writes (profile ``ros2``, ``ros2msg`` schemas, ``cdr`` channels
carrying ``offered_qos_profiles`` and ``topic_type_hash``, chunks with message indexes, a summary
with statistics and chunk indexes, and a final ``rosbag2`` metadata record).
"""

from __future__ import annotations

import os
from pathlib import Path
from types import TracebackType
from typing import Any, Mapping, Sequence

from mcap.well_known import MessageEncoding, Profile, SchemaEncoding
from mcap.writer import LIBRARY_IDENTIFIER, CompressionType, Writer

from .errors import BagError, BagExistsError
from .metadata import TopicRecord, build_metadata, dump_metadata, dump_qos_profiles
from .msgdefs import message_definition
from .typehash import type_hash as compute_type_hash

DEFAULT_CHUNK_SIZE = 768 * 1024
"""Chunk size in bytes: mcap's C++ ``DefaultChunkSize`` (1024 * 768), which rosbag2's mcap plugin
uses unless a storage preset says otherwise.

An MCAP message record costs 31 bytes plus the CDR payload. One loop sample of our four topics is
Measurement 36 + VcmCommand 45 + PlantState 84 + ControllerState ~228 (RISE-NN, 11 weights) bytes
of payload, about 520 bytes recorded, so a chunk holds about 1500 samples (~2400 PD samples).
A crash therefore loses at most that many samples: the reader recovers every complete chunk.
"""

_COMPRESSION = {None: CompressionType.NONE, "": CompressionType.NONE,
                "zstd": CompressionType.ZSTD, "lz4": CompressionType.LZ4}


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
        self.bag_dir.mkdir(parents=True, exist_ok=True)
        self.file_name = f"{self.bag_dir.resolve().name}_0.mcap"
        self.mcap_path = self.bag_dir / self.file_name
        self._msg_search_paths = list(msg_search_paths)
        self._stream = open(self.mcap_path, "wb")
        self._writer = Writer(
            self._stream, chunk_size=chunk_size, compression=_COMPRESSION[compression]
        )
        self._writer.start(profile=Profile.ROS2, library=f"hdd_tools.bag; {LIBRARY_IDENTIFIER}")
        self._schemas: dict[str, int] = {}
        self._channels: dict[str, int] = {}
        self._topics: dict[str, TopicRecord] = {}
        self._custom_data: dict[str, str] = {}
        self._start_ns: int | None = None
        self._end_ns: int | None = None
        self._closed = False

    def add_topic(
        self,
        name: str,
        type_name: str,
        qos_profiles: list[dict[str, Any]],
        type_hash: str = "",
        schema_text: str | None = None,
    ) -> None:
        """Register a topic. Without ``schema_text`` the .msg files are looked up; an empty
        ``type_hash`` is computed from the definition."""
        self._check_open()
        if name in self._topics:
            raise BagError(f"topic {name} already added")
        if schema_text is None:
            schema_text = message_definition(type_name, self._msg_search_paths)
        if not type_hash:
            type_hash = compute_type_hash(type_name, schema_text)
        if type_name not in self._schemas:
            self._schemas[type_name] = self._writer.register_schema(
                name=type_name, encoding=SchemaEncoding.ROS2, data=schema_text.encode("utf-8")
            )
        self._channels[name] = self._writer.register_channel(
            topic=name,
            message_encoding=MessageEncoding.CDR,
            schema_id=self._schemas[type_name],
            metadata={
                "offered_qos_profiles": dump_qos_profiles(qos_profiles),
                "topic_type_hash": type_hash,
            },
        )
        self._topics[name] = TopicRecord(
            name=name, type=type_name, offered_qos_profiles=list(qos_profiles),
            type_description_hash=type_hash,
        )

    def write(self, topic: str, data: bytes, log_time_ns: int, publish_time_ns: int) -> None:
        """Append one serialised (CDR) message; log time = receive time, publish = send time."""
        self._check_open()
        channel = self._channels.get(topic)
        if channel is None:
            raise BagError(f"unknown topic {topic}: call add_topic first")
        self._writer.add_message(
            channel_id=channel, log_time=log_time_ns, data=data, publish_time=publish_time_ns
        )
        self._topics[topic].message_count += 1
        if self._start_ns is None or log_time_ns < self._start_ns:
            self._start_ns = log_time_ns
        if self._end_ns is None or log_time_ns > self._end_ns:
            self._end_ns = log_time_ns

    def set_custom_data(self, key: str, value: str) -> None:
        """Set one ``custom_data`` entry of metadata.yaml (as ``--custom-data KEY=VALUE``)."""
        self._check_open()
        self._custom_data[str(key)] = str(value)

    def add_metadata(self, name: str, data: Mapping[str, str]) -> None:
        """Write an MCAP Metadata record now; unlike custom_data it survives a crash."""
        self._check_open()
        self._writer.add_metadata(name, {str(k): str(v) for k, v in data.items()})

    def flush(self) -> None:
        """Close the chunk in progress and flush it to disk (bounds what a crash loses)."""
        self._check_open()
        self._writer.flush()

    @property
    def message_count(self) -> int:
        """Messages written so far."""
        return sum(t.message_count for t in self._topics.values())

    def metadata_document(self) -> dict[str, Any]:
        """The metadata.yaml document as it would be written now."""
        start = self._start_ns or 0
        duration = (self._end_ns - start) if self._end_ns is not None else 0
        return build_metadata(
            self.file_name, list(self._topics.values()), start, duration, self._custom_data
        )

    def close(self) -> None:
        """Finalise: ``rosbag2`` metadata record, summary, footer, then metadata.yaml."""
        if self._closed:
            return
        self._closed = True
        text = dump_metadata(self.metadata_document())
        try:
            self._writer.add_metadata("rosbag2", {"serialized_metadata": text})
            self._writer.finish()
        finally:
            self._stream.close()
        (self.bag_dir / "metadata.yaml").write_text(text, encoding="utf-8")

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
