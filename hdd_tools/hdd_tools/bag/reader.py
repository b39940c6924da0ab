"""Read rosbag2 MCAP bags (a bag directory or a single ``.mcap`` file) without ROS.

``open_bag`` takes a file's topics, message counts and times from its MCAP summary (the Statistics record's
``channel_message_counts``) without reading a chunk; a file whose summary is missing or damaged is read once instead,
counting without keeping a message (``Bag.counts_source`` says which). Opening a bag takes memory for its topics
only, however long the run. A topic's messages are read when asked for
(``raw``, ``messages``), or chunk by chunk (``iter_chunks``: what read_series decodes into arrays). A file cut
short (recorder killed, disk full) is read up to its last complete chunk and the bag is flagged ``truncated``;
bad input raises a :class:`~hdd_tools.bag.errors.BagError` subclass whose message is one line.
"""

from __future__ import annotations

import heapq
import logging
import os
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Iterable, Iterator, NamedTuple

import yaml

from ._mcapscan import ChannelMessages, FileScan, iter_mcap_chunks, iter_mcap_topic_chunks, scan_mcap
from ._mcapsummary import read_summary
from .errors import BagNotFoundError, NotABagError
from .metadata import load_qos_profiles, parse_metadata

COUNTS_FROM_SUMMARY = "summary"  # Bag.counts_source: every file's counts from its MCAP summary
COUNTS_FROM_SCAN = "scan"  # at least one file read through (its summary missing or damaged)
_log = logging.getLogger(__name__)


class BagMessage(NamedTuple):
    """One recorded message: CDR bytes and its times in ns since the epoch."""

    topic: str
    type: str
    data: bytes
    log_time: int
    publish_time: int


@dataclass(frozen=True)
class TopicInfo:
    """A topic of the bag, merged over its files."""

    name: str
    type: str
    count: int
    serialization_format: str
    offered_qos_profiles: list[dict[str, Any]]
    type_hash: str
    schema_encoding: str
    schema_text: str


@dataclass
class Bag:
    """An opened bag: topics, counts, times, custom data, metadata records and the messages."""

    path: Path
    files: list[Path]
    topics: dict[str, TopicInfo]
    custom_data: dict[str, str]
    metadata_records: dict[str, dict[str, str]]
    metadata: dict[str, Any] | None
    truncated: bool = False
    truncation_detail: str = ""
    counts_source: str = COUNTS_FROM_SCAN  # COUNTS_FROM_SUMMARY or COUNTS_FROM_SCAN
    summary_problem: str = ""  # why a file's summary was not used ("" when every summary was)
    _messages: dict[str, ChannelMessages] = field(default_factory=dict, repr=False)  # the topics read so far
    _times: dict[str, tuple[int, int]] = field(default_factory=dict, repr=False)  # topic -> first, last log time

    @property
    def message_count(self) -> int:
        """Messages actually read (all topics)."""
        return sum(t.count for t in self.topics.values())

    @property
    def start_ns(self) -> int:
        """Earliest log time, 0 for a bag without messages."""
        starts = [first for first, _ in self._times.values()]
        return min(starts) if starts else 0

    @property
    def end_ns(self) -> int:
        """Latest log time, 0 for a bag without messages."""
        ends = [last for _, last in self._times.values()]
        return max(ends) if ends else 0

    @property
    def duration_ns(self) -> int:
        """End minus start log time."""
        return self.end_ns - self.start_ns

    @property
    def size_bytes(self) -> int:
        """Bytes of the bag's storage files on disk (what rosbag2 reports as bag size)."""
        return sum(f.stat().st_size for f in self.files)

    @property
    def storage_id(self) -> str:
        """Always ``mcap`` here (the only storage this reader handles)."""
        return "mcap"

    @property
    def ros_distro(self) -> str:
        """The distro recorded in the metadata, ``unknown`` when absent."""
        return str((self.metadata or {}).get("ros_distro") or "unknown")

    @property
    def truncation_message(self) -> str:
        """The line the CLIs print for a truncated bag (empty when complete)."""
        if not self.truncated:
            return ""
        return f"bag truncated: read {self.message_count} messages up to the last complete chunk"

    def raw(self, topic: str) -> ChannelMessages:
        """All messages of one topic in file order (read on the first call, then kept)."""
        if topic not in self._messages:
            into = ChannelMessages()
            for part in self.iter_chunks(topic):
                into.log_times += part.log_times
                into.publish_times += part.publish_times
                into.data += part.data
            self._messages[topic] = into
        return self._messages[topic]

    def iter_chunks(self, topic: str) -> Iterator[ChannelMessages]:
        """The messages of ``topic`` in file order, chunk by chunk (one chunk's messages in memory at a time)."""
        if topic in self._messages:
            yield self._messages[topic]
            return
        if topic not in self.topics:
            return
        for f in self.files:
            for messages in iter_mcap_chunks(f, {topic}):
                yield from messages.values()

    def iter_topic_chunks(self, topics: Iterable[str]) -> Iterator[dict[str, ChannelMessages]]:
        """The messages of several topics in one pass over the files, chunk by chunk: {topic: that chunk's}."""
        wanted = {t for t in topics if t in self.topics}
        if wanted:
            for f in self.files:
                yield from iter_mcap_topic_chunks(f, wanted)

    def messages(
        self, topics: Iterable[str] | str | None = None, start_offset_ns: int = 0
    ) -> Iterator[BagMessage]:
        """Messages in log-time order (ties keep file order), optionally filtered by topic and
        skipping those earlier than ``start_offset_ns`` after the bag's start."""
        wanted = [topics] if isinstance(topics, str) else topics
        names = [t for t in self.topics if wanted is None or t in set(wanted)]
        threshold = self.start_ns + start_offset_ns

        def one(name: str, rank: int) -> Iterator[tuple[int, int, int, BagMessage]]:
            per, typ = self.raw(name), self.topics[name].type
            order = sorted(range(len(per.data)), key=per.log_times.__getitem__)
            for i in order:
                if per.log_times[i] >= threshold:
                    msg = BagMessage(name, typ, per.data[i], per.log_times[i], per.publish_times[i])
                    yield (per.log_times[i], rank, i, msg)

        for item in heapq.merge(*(one(n, r) for r, n in enumerate(names))):
            yield item[3]


def _bag_files(path: Path) -> tuple[list[Path], dict[str, Any] | None]:
    """The .mcap files of a bag path and the parsed metadata.yaml, if any."""
    if not path.exists():
        raise BagNotFoundError(f"no such bag: {path}")
    meta_file = path / "metadata.yaml" if path.is_dir() else path.parent / "metadata.yaml"
    metadata: dict[str, Any] | None = None
    if meta_file.is_file():
        try:
            metadata = parse_metadata(meta_file.read_text(encoding="utf-8"))
        except (ValueError, yaml.YAMLError, UnicodeDecodeError):
            if path.is_dir():
                raise NotABagError(f"unreadable metadata.yaml in {path}") from None
    if path.is_file():
        if metadata and path.name not in metadata.get("relative_file_paths", []):
            metadata = None  # a sibling metadata.yaml about other files
        return [path], metadata
    if metadata is not None:
        storage = metadata.get("storage_identifier", "mcap")
        if storage != "mcap":
            raise NotABagError(f"unsupported storage {storage!r} in {path} (only mcap)")
        files = [path / p for p in metadata.get("relative_file_paths", [])]
        missing = [f for f in files if not f.is_file()]
        if missing:
            raise NotABagError(f"bag file listed in metadata.yaml is missing: {missing[0]}")
        if files:
            return files, metadata
    files = sorted(path.glob("*.mcap"))
    if not files:
        raise NotABagError(f"not a bag directory (no metadata.yaml, no .mcap file): {path}")
    return files, metadata


def _embedded_metadata(scans: list[FileScan]) -> dict[str, Any] | None:
    for scan in scans:
        for record in scan.metadata:
            if record.name == "rosbag2" and "serialized_metadata" in record.metadata:
                try:
                    return parse_metadata(record.metadata["serialized_metadata"])
                except (ValueError, yaml.YAMLError):
                    return None
    return None


def open_bag(path: str | os.PathLike[str]) -> Bag:
    """Open a bag directory or an ``.mcap`` file: its topics, counts and times (the messages are read when asked
    for).

    Raises BagNotFoundError, NotABagError or EmptyBagError (all BagError) for bad input.
    """
    bag_path = Path(path)
    files, metadata = _bag_files(bag_path)
    scans: list[FileScan] = []
    problems: list[str] = []
    for f in files:
        scan, problem = read_summary(f)
        if scan is None:  # counts and times in one pass, no message kept
            _log.info("%s: counting messages in one pass: %s", f, problem)
            problems.append(f"{f.name}: {problem}")
            scan = scan_mcap(f, topics=())
        scans.append(scan)
    for f, scan in zip(files, scans):
        if scan.header is not None and scan.header.profile not in ("ros2", ""):
            raise NotABagError(f"MCAP profile {scan.header.profile!r} is not ros2: {f}")
    if metadata is None:
        metadata = _embedded_metadata(scans)

    counts: dict[str, int] = {}
    times: dict[str, tuple[int, int]] = {}
    topics: dict[str, TopicInfo] = {}
    for scan in scans:
        for cid, channel in scan.channels.items():
            schema = scan.schemas.get(channel.schema_id)
            n = scan.counts.get(cid, 0)
            counts[channel.topic] = counts.get(channel.topic, 0) + n
            if n:
                first, last = scan.first_log[cid], scan.last_log[cid]
                old_times = times.get(channel.topic)
                times[channel.topic] = (first, last) if old_times is None else (
                    min(first, old_times[0]), max(last, old_times[1]))
            old = topics.get(channel.topic)
            topics[channel.topic] = TopicInfo(
                name=channel.topic,
                type=schema.name if schema else (old.type if old else ""),
                count=counts[channel.topic],
                serialization_format=channel.message_encoding,
                offered_qos_profiles=load_qos_profiles(
                    channel.metadata.get("offered_qos_profiles")
                ),
                type_hash=channel.metadata.get("topic_type_hash", ""),
                schema_encoding=schema.encoding if schema else "",
                schema_text=schema.data.decode("utf-8", "replace") if schema else "",
            )

    records: dict[str, dict[str, str]] = {}
    for scan in scans:
        for record in scan.metadata:
            records.setdefault(record.name, {}).update(record.metadata)
    custom = {str(k): str(v) for k, v in ((metadata or {}).get("custom_data") or {}).items()}
    incomplete = [s for s in scans if not s.complete]
    return Bag(
        path=bag_path,
        files=files,
        topics=dict(sorted(topics.items())),
        custom_data=custom,
        metadata_records=records,
        metadata=metadata,
        truncated=bool(incomplete),
        truncation_detail="; ".join(s.error for s in incomplete),
        counts_source=COUNTS_FROM_SCAN if problems else COUNTS_FROM_SUMMARY,
        summary_problem="; ".join(problems),
        _times=times,
    )
