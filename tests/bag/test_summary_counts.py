"""Message counts from the MCAP summary, and the streaming pass when the summary is cut off or damaged.

The expected counts come from the messages the test wrote (write_run: one message per topic and sample) and from
a full pass of mcap's own reader, never from the summary the writer wrote.
"""

from __future__ import annotations

import shutil
import struct
from pathlib import Path
from types import SimpleNamespace

import pytest
from mcap.reader import make_reader

from hdd_tools.bag import open_bag
from hdd_tools.bag.info import format_info
from hdd_tools.bag.reader import COUNTS_FROM_SCAN, COUNTS_FROM_SUMMARY

N = 600


def _mcap_of(bag_dir: Path) -> Path:
    return next(bag_dir.glob("*.mcap"))


def _full_pass_counts(path: Path) -> tuple[dict[str, int], int, int]:
    """Messages per topic and first/last log time, from mcap's reader going through every message."""
    counts: dict[str, int] = {}
    times = []
    with open(path, "rb") as f:
        for _schema, channel, message in make_reader(f).iter_messages():
            counts[channel.topic] = counts.get(channel.topic, 0) + 1
            times.append(message.log_time)
    return counts, min(times), max(times)


@pytest.fixture
def recorded(tmp_path: Path, synth: SimpleNamespace) -> Path:
    bag_dir = tmp_path / "run"
    synth.write_run(bag_dir, n=N, chunk_size=2048, custom={"scenario": "step", "controller_type": "pd"})
    return bag_dir


def _summary_layout(path: Path) -> tuple[int, int]:
    """(end of the last chunk, offset of the Statistics record) from the file's own summary."""
    with open(path, "rb") as f:
        reader = make_reader(f)
        summary = reader.get_summary()
        assert summary is not None and len(summary.chunk_indexes) > 3
        last = max(summary.chunk_indexes, key=lambda c: c.chunk_start_offset)
        f.seek(-37, 2)
        summary_start = struct.unpack_from("<Q", f.read(37), 9)[0]
    raw = path.read_bytes()
    pos = summary_start
    while raw[pos] != 0x0B:  # the Statistics record
        pos += 9 + struct.unpack_from("<Q", raw, pos + 1)[0]
    return last.chunk_start_offset + last.chunk_length, pos


def test_counts_from_the_summary_equal_a_full_pass(recorded: Path) -> None:
    bag = open_bag(recorded)
    counts, first, last = _full_pass_counts(_mcap_of(recorded))
    assert bag.counts_source == COUNTS_FROM_SUMMARY and bag.summary_problem == ""
    assert {name: t.count for name, t in bag.topics.items()} == counts == {t: N for t in counts}
    assert (bag.start_ns, bag.end_ns) == (first, last) and not bag.truncated
    assert bag.metadata_records["run_info"] == {"scenario": "step", "controller_type": "pd"}


def test_summary_cut_off_after_the_last_chunk_counts_in_one_pass(recorded: Path, tmp_path: Path) -> None:
    path = _mcap_of(recorded)
    chunks_end, _ = _summary_layout(path)
    whole = open_bag(recorded)
    cut = tmp_path / "cut.mcap"
    cut.write_bytes(path.read_bytes()[:chunks_end])
    bag = open_bag(cut)
    assert bag.counts_source == COUNTS_FROM_SCAN and "cut short" in bag.summary_problem
    assert {name: t.count for name, t in bag.topics.items() if t.count} == {t: N for t in _full_pass_counts(path)[0]}
    assert (bag.start_ns, bag.end_ns) == (whole.start_ns, whole.end_ns)
    assert bag.truncated and bag.metadata_records == whole.metadata_records


@pytest.mark.parametrize("crc", ["kept", "zeroed"])
def test_damaged_summary_counts_in_one_pass(recorded: Path, tmp_path: Path, crc: str) -> None:
    path = _mcap_of(recorded)
    _, statistics_at = _summary_layout(path)
    raw = bytearray(path.read_bytes())
    # Statistics body: message_count u64, schema_count u16, channel_count u32, ... : a message count one too high
    count_at = statistics_at + 9
    struct.pack_into("<Q", raw, count_at, struct.unpack_from("<Q", raw, count_at)[0] + 1)
    if crc == "zeroed":  # a writer that computes no crc: the records themselves must not add up
        raw[-12:-8] = b"\0\0\0\0"
    damaged = tmp_path / "damaged"
    shutil.copytree(recorded, damaged)
    _mcap_of(damaged).write_bytes(bytes(raw))
    bag = open_bag(damaged)
    assert bag.counts_source == COUNTS_FROM_SCAN
    assert ("crc mismatch" if crc == "kept" else "do not add up") in bag.summary_problem
    assert {name: t.count for name, t in bag.topics.items()} == _full_pass_counts(path)[0]
    assert format_info(bag) == format_info(open_bag(recorded))


def test_footer_pointing_outside_the_file_counts_in_one_pass(recorded: Path) -> None:
    path = _mcap_of(recorded)
    raw = bytearray(path.read_bytes())
    struct.pack_into("<Q", raw, len(raw) - 37 + 9, len(raw) * 2)  # the footer's summary start
    path.write_bytes(bytes(raw))
    bag = open_bag(recorded)
    assert bag.counts_source == COUNTS_FROM_SCAN and "outside the file" in bag.summary_problem
    assert bag.message_count == 4 * N


def test_chunks_read_through_their_indexes_equal_a_record_walk(recorded: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    """The message-index path and the record-by-record walk of the same chunks give the same messages, counts
    and times (and the index path is taken: one walk per chunk with schema or channel records at most)."""
    from hdd_tools.bag import _mcapscan

    path = _mcap_of(recorded)
    topics = {"/hdd/controller_state", "/hdd/plant_state"}

    def read() -> tuple[list[tuple[str, list[int], list[int], list[bytes]]], dict[int, int]]:
        got = [(topic, m.log_times, m.publish_times, m.data)
               for chunk in _mcapscan.iter_mcap_topic_chunks(path, topics) for topic, m in chunk.items()]
        scan = _mcapscan.scan_mcap(path, topics)
        return got, {**scan.counts, **{-k: v for k, v in scan.first_log.items()}}

    walks = []
    split = _mcapscan._split_chunk
    monkeypatch.setattr(_mcapscan, "_split_chunk", lambda buf, scan: walks.append(1) or split(buf, scan))
    indexed = read()
    chunks = len(walks)
    monkeypatch.setattr(_mcapscan, "_take_indexed", lambda *a: False)
    walked = read()
    assert indexed == walked and len(walks) > 10 * chunks
