"""The MCAP records BagWriter encodes itself, checked record by record with mcap's readers.

One bag of three topics (two share a schema), 3000 messages over many small chunks, a metadata
record and custom data, uncompressed, zstd and lz4. Expected values come from the test's own
message list and the MCAP spec (offsets, crc32s, chunking rule), never from the writer.
"""

from __future__ import annotations

import io
import struct
import zlib
from pathlib import Path
from types import SimpleNamespace
from typing import Any, NamedTuple

import lz4.frame
import pytest
import yaml
import zstandard
from mcap.reader import make_reader
from mcap.records import (
    Channel, Chunk, ChunkIndex, DataEnd, Footer, Header, Message, MessageIndex, Metadata,
    MetadataIndex, Schema, Statistics, SummaryOffset,
)
from mcap.stream_reader import CRCValidationError, StreamReader, breakup_chunk

from hdd_tools.bag import (
    BagError, BagWriter, message_definition, open_bag, qos_profile, read_series, type_hash,
)

MEAS, CMD = "hdd_interfaces/msg/Measurement", "hdd_interfaces/msg/VcmCommand"
TOPICS = {"/hdd/measurement": MEAS, "/hdd/command": CMD, "/aux/measurement": MEAS}
IDS = {"/hdd/measurement": 1, "/hdd/command": 2, "/aux/measurement": 3}  # add_topic order
DEPTH = {"/hdd/measurement": 100, "/hdd/command": 50, "/aux/measurement": 7}
GIVEN_HASH = "RIHS01_" + "ab" * 32  # passed for /hdd/command; the others are computed
N = 3000
CHUNK_SIZE = 8192
T0 = 1_700_000_000_000_000_000
RUN_INFO = {"scenario": "step", "controller_type": "rise_nn", "note": "ünïcode"}
CUSTOM = {"scenario": "step", "operator": "ci"}
COMPRESSIONS = [None, "zstd", "lz4"]


class Msg(NamedTuple):
    topic: str
    data: bytes
    log_time: int
    publish_time: int


def _topic_of(i: int) -> str:
    return ("/hdd/measurement", "/hdd/measurement", "/hdd/command", "/hdd/command",
            "/aux/measurement")[i % 5]


def _expected(synth: SimpleNamespace) -> list[Msg]:
    """The messages in arrival order: strictly increasing log times, payloads from mcap_ros2."""
    enc = synth.encoders()
    out = []
    for i in range(N):
        topic = _topic_of(i)
        common = {"stamp": {"sec": i // 10_000, "nanosec": (i % 10_000) * 100_000}, "sample": i,
                  "sample_time": 1e-4}
        if TOPICS[topic] == MEAS:
            msg = {**common, "y": i * 1e-9 + (0.5 if topic.startswith("/aux") else 0.0)}
        else:
            msg = {**common, "u": -i * 1e-3, "u_raw": -i * 1.1e-3, "saturated": i % 11 == 0}
        log = T0 + i * 50_000 + i % 7
        out.append(Msg(topic, enc[TOPICS[topic]](msg), log, log - 1000 - i % 13))
    return out


def _write(bag_dir: Path, synth: SimpleNamespace, compression: str | None,
           expected: list[Msg]) -> Path:
    with BagWriter(bag_dir, chunk_size=CHUNK_SIZE, compression=compression,
                   msg_search_paths=synth.MSG_PATHS) as bag:
        bag.add_metadata("run_info", RUN_INFO)
        for topic, typ in TOPICS.items():
            bag.add_topic(topic, typ, [qos_profile(depth=DEPTH[topic])],
                          GIVEN_HASH if topic == "/hdd/command" else "")
        for key, value in CUSTOM.items():
            bag.set_custom_data(key, value)
        for m in expected:
            bag.write(m.topic, m.data, m.log_time, m.publish_time)
        assert bag.message_count == N
    return bag_dir / f"{bag_dir.name}_0.mcap"


@pytest.fixture
def expected(synth: SimpleNamespace) -> list[Msg]:
    return _expected(synth)


@pytest.fixture(params=COMPRESSIONS, ids=lambda c: c or "none")
def bag(request: pytest.FixtureRequest, tmp_path: Path, synth: SimpleNamespace,
        expected: list[Msg]) -> tuple[Path, str | None]:
    return _write(tmp_path / "bag", synth, request.param, expected), request.param


def _schema_text(synth: SimpleNamespace, typ: str) -> str:
    return message_definition(typ, synth.MSG_PATHS)


def _decompress(chunk: Chunk) -> bytes:
    if chunk.compression == "zstd":
        return zstandard.ZstdDecompressor().decompress(chunk.data,
                                                       max_output_size=chunk.uncompressed_size)
    if chunk.compression == "lz4":
        return lz4.frame.decompress(chunk.data)
    assert chunk.compression == ""
    return chunk.data


def _records(buf: bytes) -> list[tuple[int, int, int]]:
    """(opcode, offset, total length) of the records of ``buf`` (spec framing)."""
    out, pos = [], 0
    while pos < len(buf):
        opcode, length = struct.unpack_from("<BQ", buf, pos)
        out.append((opcode, pos, 9 + length))
        pos += 9 + length
    assert pos == len(buf)
    return out


def test_indexed_read(bag: tuple[Path, str | None], expected: list[Msg],
                      synth: SimpleNamespace) -> None:
    path, compression = bag
    with open(path, "rb") as f:
        reader = make_reader(f, validate_crcs=True)
        header = reader.get_header()
        assert header.profile == "ros2"
        assert header.library.startswith("hdd_tools.bag; mcap-python/")
        got = [(c.topic, c.id, m.data, m.log_time, m.publish_time, m.sequence)
               for _s, c, m in reader.iter_messages()]
        assert got == [(m.topic, IDS[m.topic], m.data, m.log_time, m.publish_time, 0)
                       for m in expected]
        summary = reader.get_summary()
        assert summary is not None and summary.statistics is not None
        metadata = {r.name: r.metadata for r in reader.iter_metadata()}

    stats = summary.statistics
    assert stats.message_count == N
    assert dict(stats.channel_message_counts) == {1: 1200, 2: 1200, 3: 600}
    assert (stats.schema_count, stats.channel_count) == (2, 3)
    assert (stats.attachment_count, stats.metadata_count) == (0, 2)
    assert stats.message_start_time == expected[0].log_time
    assert stats.message_end_time == expected[-1].log_time

    assert {i: (s.name, s.encoding, s.data) for i, s in summary.schemas.items()} == {
        1: (MEAS, "ros2msg", _schema_text(synth, MEAS).encode()),
        2: (CMD, "ros2msg", _schema_text(synth, CMD).encode()),
    }
    assert {i: (c.topic, c.message_encoding, c.schema_id) for i, c in summary.channels.items()} == {
        1: ("/hdd/measurement", "cdr", 1), 2: ("/hdd/command", "cdr", 2),
        3: ("/aux/measurement", "cdr", 1),
    }
    for topic, cid in IDS.items():
        meta = summary.channels[cid].metadata
        assert list(meta) == ["offered_qos_profiles", "topic_type_hash"]
        assert yaml.safe_load(meta["offered_qos_profiles"]) == [qos_profile(depth=DEPTH[topic])]
        want_hash = (GIVEN_HASH if topic == "/hdd/command"
                     else type_hash(TOPICS[topic], _schema_text(synth, TOPICS[topic])))
        assert meta["topic_type_hash"] == want_hash and want_hash.startswith("RIHS01_")

    chunks = summary.chunk_indexes
    assert stats.chunk_count == len(chunks) >= 3
    # ~70 bytes per message record: far more than 3 chunks of 8 KiB
    assert len(chunks) >= N * 67 // CHUNK_SIZE
    assert chunks[0].message_start_time == expected[0].log_time
    assert chunks[-1].message_end_time == expected[-1].log_time
    for a, b in zip(chunks, chunks[1:]):
        assert a.message_start_time <= a.message_end_time < b.message_start_time
        assert a.chunk_start_offset + a.chunk_length + a.message_index_length <= b.chunk_start_offset
    for ci in chunks:
        assert ci.compression == (compression or "")
        if compression is None:
            assert ci.compressed_size == ci.uncompressed_size
        assert sorted(ci.message_index_offsets) == [1, 2, 3]  # every chunk has all three topics

    assert [m.name for m in summary.metadata_indexes] == ["run_info", "rosbag2"]
    assert metadata["run_info"] == RUN_INFO
    info = yaml.safe_load(metadata["rosbag2"]["serialized_metadata"])["rosbag2_bagfile_information"]
    assert info["message_count"] == N and info["custom_data"] == CUSTOM
    assert info["compression_format"] == "" and info["storage_identifier"] == "mcap"
    assert {t["topic_metadata"]["name"]: t["message_count"]
            for t in info["topics_with_message_count"]} == {
        "/hdd/measurement": 1200, "/hdd/command": 1200, "/aux/measurement": 600}
    assert info["starting_time"]["nanoseconds_since_epoch"] == expected[0].log_time
    assert info["duration"]["nanoseconds"] == expected[-1].log_time - expected[0].log_time
    on_disk = (path.parent / "metadata.yaml").read_text(encoding="utf-8")
    assert on_disk == metadata["rosbag2"]["serialized_metadata"]


class _NoSeek(io.RawIOBase):
    """A pipe-like stream: make_reader must fall back to its non-seeking reader."""

    def __init__(self, data: bytes) -> None:
        self._inner = io.BytesIO(data)

    def readable(self) -> bool:
        return True

    def seekable(self) -> bool:
        return False

    def readinto(self, b: Any) -> int:
        return self._inner.readinto(b)


def test_non_seeking_read(bag: tuple[Path, str | None], expected: list[Msg]) -> None:
    path, _ = bag
    reader = make_reader(_NoSeek(path.read_bytes()), validate_crcs=True)
    assert type(reader).__name__ == "NonSeekingReader"
    got = [(c.topic, c.id, m.data, m.log_time, m.publish_time) for _s, c, m in reader.iter_messages()]
    assert got == [(m.topic, IDS[m.topic], m.data, m.log_time, m.publish_time) for m in expected]


def test_stream_records(bag: tuple[Path, str | None], expected: list[Msg]) -> None:
    """Every record in file order, chunk contents, message indexes, summary offsets, footer crc."""
    path, compression = bag
    raw = path.read_bytes()
    assert raw[:8] == raw[-8:] == b"\x89MCAP0\r\n"
    records = list(StreamReader(io.BytesIO(raw), emit_chunks=True, validate_crcs=True).records)
    kinds = [type(r).__name__ for r in records]
    n_chunks = kinds.count("Chunk")
    assert n_chunks >= 3
    # data section: header, run_info, chunks each followed by its 3 message indexes, the rosbag2
    # record before the last chunk (mcap's and rosbag2's order), DataEnd; then the summary
    data_kinds = ["Header", "Metadata"] + (["Chunk"] + ["MessageIndex"] * 3) * (n_chunks - 1) \
        + ["Metadata", "Chunk"] + ["MessageIndex"] * 3 + ["DataEnd"]
    summary_kinds = ["Schema"] * 2 + ["Channel"] * 3 + ["Statistics"] + ["ChunkIndex"] * n_chunks \
        + ["MetadataIndex"] * 2 + ["SummaryOffset"] * 6 + ["Footer"]
    assert kinds == data_kinds + summary_kinds
    assert isinstance(records[0], Header) and records[0].profile == "ros2"
    assert isinstance(records[1], Metadata) and records[1].metadata == RUN_INFO
    data_end = records[len(data_kinds) - 1]
    assert isinstance(data_end, DataEnd) and data_end.data_section_crc == 0  # 0: not computed

    # chunk contents: the arrival-order message stream, exact bytes and times
    got: list[Msg] = []
    names = {cid: topic for topic, cid in IDS.items()}
    chunks = [r for r in records if isinstance(r, Chunk)]
    for k, chunk in enumerate(chunks):
        assert chunk.compression == (compression or "")
        data = _decompress(chunk)
        assert len(data) == chunk.uncompressed_size
        assert chunk.uncompressed_crc == zlib.crc32(data) != 0  # a real crc, not "unchecked"
        inner = breakup_chunk(chunk, validate_crc=True)
        kinds_in = [type(r).__name__ for r in inner]
        head = ["Schema", "Channel", "Schema", "Channel", "Channel"] if k == 0 else []
        assert kinds_in == head + ["Message"] * (len(inner) - len(head))
        msgs = [r for r in inner if isinstance(r, Message)]
        got += [Msg(names[m.channel_id], m.data, m.log_time, m.publish_time) for m in msgs]
        assert chunk.message_start_time == min(m.log_time for m in msgs)
        assert chunk.message_end_time == max(m.log_time for m in msgs)
        framed = _records(data)
        if k < len(chunks) - 1:  # closed as soon as its records exceeded chunk_size
            assert chunk.uncompressed_size > CHUNK_SIZE >= chunk.uncompressed_size - framed[-1][2]
        # message indexes after the chunk: channels in first-message order, (log time, offset)
        at = records.index(chunk)
        indexes = records[at + 1 : at + 4]
        assert all(isinstance(i, MessageIndex) for i in indexes)
        offsets = {cid: [] for cid in IDS.values()}
        for opcode, pos, _len in framed:
            if opcode == 0x05:
                cid, _seq, log_time = struct.unpack_from("<HIQ", data, pos + 9)
                offsets[cid].append((log_time, pos))
        first = sorted(offsets, key=lambda cid: offsets[cid][0][1])
        assert [i.channel_id for i in indexes] == first
        assert {i.channel_id: i.records for i in indexes} == offsets
    assert got == expected

    # summary records equal what the data section holds
    schemas = [r for r in records if isinstance(r, Schema)]
    channels = [r for r in records if isinstance(r, Channel)]
    first_chunk = breakup_chunk(chunks[0])
    assert schemas == [r for r in first_chunk if isinstance(r, Schema)]
    assert channels == [r for r in first_chunk if isinstance(r, Channel)]
    stats = next(r for r in records if isinstance(r, Statistics))
    assert stats.chunk_count == n_chunks and stats.message_count == N

    # chunk indexes point at the chunk and message index records in the file
    chunk_indexes = [r for r in records if isinstance(r, ChunkIndex)]
    for ci, chunk in zip(chunk_indexes, chunks):
        opcode, length = struct.unpack_from("<BQ", raw, ci.chunk_start_offset)
        assert opcode == 0x06 and 9 + length == ci.chunk_length
        assert (ci.message_start_time, ci.message_end_time) == (
            chunk.message_start_time, chunk.message_end_time)
        assert (ci.compressed_size, ci.uncompressed_size) == (len(chunk.data), chunk.uncompressed_size)
        pos = ci.chunk_start_offset + ci.chunk_length
        for cid, offset in ci.message_index_offsets.items():
            assert offset == pos
            opcode, length, channel_id = struct.unpack_from("<BQH", raw, offset)
            assert (opcode, channel_id) == (0x07, cid)
            pos += 9 + length
        assert pos - ci.chunk_start_offset - ci.chunk_length == ci.message_index_length
    metadata_indexes = [r for r in records if isinstance(r, MetadataIndex)]
    for mi in metadata_indexes:
        opcode, length, name_len = struct.unpack_from("<BQI", raw, mi.offset)
        assert opcode == 0x0C and 9 + length == mi.length
        assert raw[mi.offset + 13 : mi.offset + 13 + name_len].decode() == mi.name

    # summary offsets cover their groups; footer crc per spec
    footer = records[-1]
    assert isinstance(footer, Footer)
    footer_at = len(raw) - 8 - (9 + 20)
    assert raw[footer_at] == 0x02
    offsets_ = [r for r in records if isinstance(r, SummaryOffset)]
    assert footer.summary_offset_start == footer_at - 26 * len(offsets_)
    assert [o.group_opcode for o in offsets_] == [0x03, 0x04, 0x0B, 0x08, 0x0A, 0x0D]
    pos = footer.summary_start
    for group in offsets_:
        assert group.group_start == pos
        framed = _records(raw[pos : pos + group.group_length])
        assert all(opcode == group.group_opcode for opcode, _p, _l in framed)
        pos += group.group_length
    assert [len(_records(raw[o.group_start : o.group_start + o.group_length])) for o in offsets_] \
        == [2, 3, 1, n_chunks, 0, 2]
    assert pos == footer.summary_offset_start
    assert footer.summary_crc == zlib.crc32(raw[footer.summary_start : footer_at + 25]) != 0


@pytest.mark.parametrize("compression", COMPRESSIONS, ids=lambda c: c or "none")
def test_cut_in_third_chunk_reads_two(tmp_path: Path, synth: SimpleNamespace,
                                      expected: list[Msg], compression: str | None) -> None:
    path = _write(tmp_path / "bag", synth, compression, expected)
    raw = path.read_bytes()
    with open(path, "rb") as f:
        chunks = make_reader(f).get_summary().chunk_indexes
    third = chunks[2]
    for cut, complete in [
        (third.chunk_start_offset + third.chunk_length // 2, 2),  # middle of the 3rd chunk
        (third.chunk_start_offset, 2),  # right before it
        (third.chunk_start_offset + third.chunk_length - 1, 2),  # one byte short
        (third.chunk_start_offset + third.chunk_length, 3),  # complete, its indexes lost
    ]:
        cut_path = tmp_path / f"cut_{cut}.mcap"
        cut_path.write_bytes(raw[:cut])
        kept = [m for m in expected if m.log_time <= chunks[complete - 1].message_end_time]
        assert 0 < len(kept) < N
        bag = open_bag(cut_path)
        assert bag.truncated and bag.message_count == len(kept)
        assert [Msg(m.topic, m.data, m.log_time, m.publish_time) for m in bag.messages()] == kept
        assert bag.metadata_records["run_info"] == RUN_INFO
        series = read_series(cut_path)
        for topic in TOPICS:
            assert list(series[topic]["sample"]) == [
                i for i, m in enumerate(expected) if m in kept and m.topic == topic]


def test_killed_writer_keeps_complete_chunks(tmp_path: Path, synth: SimpleNamespace,
                                             expected: list[Msg]) -> None:
    """Without close() (a SIGKILL), every complete chunk and the metadata record are on disk:
    chunks of 1 KiB, far smaller than the file's 8 KiB buffer, so they must be flushed."""
    chunk_size = 1024
    writer = BagWriter(tmp_path / "live", chunk_size=chunk_size, msg_search_paths=synth.MSG_PATHS)
    try:
        writer.add_metadata("run_info", RUN_INFO)
        for topic, typ in TOPICS.items():
            writer.add_topic(topic, typ, [qos_profile(depth=DEPTH[topic])])
        half = expected[: N // 2]
        for m in half:
            writer.write(m.topic, m.data, m.log_time, m.publish_time)
        bag = open_bag(writer.mcap_path)  # what another process sees now
        assert bag.truncated and bag.metadata_records["run_info"] == RUN_INFO
        got = [Msg(m.topic, m.data, m.log_time, m.publish_time) for m in bag.messages()]
        assert got == half[: len(got)]
        # only the open chunk is missing: at most chunk_size bytes of 67+ byte message records
        assert len(half) - chunk_size // 67 <= len(got) < len(half)
        writer.flush()
        assert open_bag(writer.mcap_path).message_count == len(half)
    finally:
        writer.close()
    assert open_bag(tmp_path / "live").message_count == len(half)


def test_out_of_order_log_times(tmp_path: Path, synth: SimpleNamespace) -> None:
    """Log times out of order (e.g. sim time vs receive order): records stay in arrival order,
    chunk and statistics times are the min/max, log-time readers sort."""
    enc = synth.encoders()[MEAS]
    n = 600
    msgs = [Msg("/m", enc({"stamp": {"sec": 0, "nanosec": i}, "sample": i, "sample_time": 1e-4,
                           "y": float(i)}), T0 + (i * 7919 % n) * 1000, T0 + i)
            for i in range(n)]  # a permutation of n distinct log times
    with BagWriter(tmp_path / "ooo", chunk_size=2048, msg_search_paths=synth.MSG_PATHS) as bag:
        bag.add_topic("/m", MEAS, [qos_profile()])
        for m in msgs:
            bag.write(m.topic, m.data, m.log_time, m.publish_time)
    path = bag.mcap_path
    chunks = [r for r in StreamReader(str(path), emit_chunks=True, validate_crcs=True).records
              if isinstance(r, Chunk)]
    assert len(chunks) >= 10
    arrival: list[Msg] = []
    unsorted = 0
    for chunk in chunks:
        inner = [r for r in breakup_chunk(chunk, validate_crc=True) if isinstance(r, Message)]
        arrival += [Msg("/m", r.data, r.log_time, r.publish_time) for r in inner]
        assert chunk.message_start_time == min(r.log_time for r in inner)
        assert chunk.message_end_time == max(r.log_time for r in inner)
        unsorted += [r.log_time for r in inner] != sorted(r.log_time for r in inner)
    assert unsorted >= len(chunks) - 1  # the test data is out of order within chunks
    assert arrival == msgs
    with open(path, "rb") as f:
        reader = make_reader(f, validate_crcs=True)
        stats = reader.get_summary().statistics
        in_time = [(m.log_time, m.data) for _s, _c, m in reader.iter_messages()]
    assert (stats.message_start_time, stats.message_end_time) == (T0, T0 + (n - 1) * 1000)
    assert in_time == sorted((m.log_time, m.data) for m in msgs)
    info = yaml.safe_load((path.parent / "metadata.yaml").read_text())
    info = info["rosbag2_bagfile_information"]
    assert info["starting_time"]["nanoseconds_since_epoch"] == T0
    assert info["duration"]["nanoseconds"] == (n - 1) * 1000
    assert [m.log_time for m in open_bag(path).messages()] == [T0 + k * 1000 for k in range(n)]


def test_crc_detects_a_flipped_byte(tmp_path: Path, synth: SimpleNamespace,
                                    expected: list[Msg]) -> None:
    path = _write(tmp_path / "bag", synth, None, expected)
    with open(path, "rb") as f:
        ci = make_reader(f).get_summary().chunk_indexes[1]
    raw = bytearray(path.read_bytes())
    raw[ci.chunk_start_offset + ci.chunk_length - 3] ^= 0xFF  # inside the last message payload
    path.write_bytes(raw)
    with open(path, "rb") as f, pytest.raises(CRCValidationError):
        list(make_reader(f, validate_crcs=True).iter_messages())


def test_no_messages_and_misuse(tmp_path: Path, synth: SimpleNamespace,
                                expected: list[Msg]) -> None:
    with BagWriter(tmp_path / "empty", msg_search_paths=synth.MSG_PATHS) as bag:
        bag.add_topic("/hdd/measurement", MEAS, [qos_profile()])
    with open(bag.mcap_path, "rb") as f:
        reader = make_reader(f, validate_crcs=True)
        assert list(reader.iter_messages()) == []
        summary = reader.get_summary()
    assert summary.statistics.message_count == summary.statistics.chunk_count == 0
    assert (summary.statistics.message_start_time, summary.statistics.message_end_time) == (0, 0)
    assert [c.topic for c in summary.channels.values()] == ["/hdd/measurement"]
    assert summary.chunk_indexes == []

    bag = BagWriter(tmp_path / "misuse", chunk_size=CHUNK_SIZE, msg_search_paths=synth.MSG_PATHS)
    bag.add_topic("/hdd/measurement", MEAS, [qos_profile()])
    first = expected[0]
    with pytest.raises(BagError, match="unknown topic"):
        bag.write("/nope", first.data, first.log_time, first.publish_time)
    with pytest.raises(TypeError):
        bag.write("/hdd/measurement", "not bytes", first.log_time, first.publish_time)
    bag.write("/hdd/measurement", first.data, first.log_time, first.publish_time)
    bag.close()
    with pytest.raises(BagError, match="already closed"):
        bag.write("/hdd/measurement", first.data, first.log_time, first.publish_time)
    with open(bag.mcap_path, "rb") as f:
        got = [(m.data, m.log_time) for _s, _c, m in make_reader(f, validate_crcs=True).iter_messages()]
    assert got == [(first.data, first.log_time)]
