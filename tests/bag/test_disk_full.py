"""A full filesystem under BagWriter: one-line error naming the file and the space left, complete chunks kept, the bag
closed as far as space allows; and the free-space check a bringup runs before it starts (hdd_tools.bag.space).

Two ways to fill the disk: a file object that refuses writes beyond a byte budget with ENOSPC (runs anywhere), and a
real tmpfs of a few MiB (`mount -t tmpfs -o size=...`, needs root: CI runs as root; skipped with the reason
otherwise). Oracles: the messages the test wrote (each carries its index), mcap's own reader, shutil.disk_usage.
"""
from __future__ import annotations

import errno
import os
import shutil
import struct
from pathlib import Path

import pytest
from hdd_tools.bag import BagDiskFullError, BagWriter, open_bag, qos_profile
from hdd_tools.bag.space import check_free_space, expected_bag_bytes, free_bytes
from mcap.reader import make_reader

TOPIC, TYPE = "/hdd/measurement", "hdd_interfaces/msg/Measurement"
REPO = Path(__file__).resolve().parents[2]
CHUNK = 16 * 1024


def _payload(i: int) -> bytes:
    # CDR of Measurement: header, stamp (sec, nanosec), sample, sample_time, y
    return b"\x00\x01\x00\x00" + struct.pack("<iIQdd", i // 1000, i % 1000, i, 1e-4, i * 1e-6)


def _writer(bag: Path) -> BagWriter:
    writer = BagWriter(bag, chunk_size=CHUNK, msg_search_paths=[REPO / "hdd_interfaces"])
    writer.add_topic(TOPIC, TYPE, [qos_profile(depth=10)])
    return writer


def _fill(writer: BagWriter, limit: int = 10_000_000) -> tuple[int, BagDiskFullError]:
    """Write messages until the disk is full: (messages written, the error)."""
    for i in range(limit):
        try:
            writer.write(TOPIC, _payload(i), 1000 + i, 1000 + i)
        except BagDiskFullError as exc:
            return i + 1, exc
    raise AssertionError("the disk never filled")


def _indices(bag: Path) -> list[int]:
    return [struct.unpack_from("<Q", m.data, 12)[0] for m in open_bag(bag).messages(topics=[TOPIC])]


class _Budget:
    """The writer's file, refusing writes past ``budget`` bytes (partial write first, then ENOSPC), as a disk does."""

    def __init__(self, real, budget: int) -> None:
        self.real, self.budget = real, budget

    def write(self, data) -> int:
        room = self.budget - self.real.tell()
        if room <= 0:
            raise OSError(errno.ENOSPC, "No space left on device")
        return self.real.write(bytes(data)[:room])

    def __getattr__(self, name: str):
        return getattr(self.real, name)


def test_a_full_disk_keeps_every_complete_chunk_and_closes_the_bag(tmp_path):
    writer = _writer(tmp_path / "bag")
    writer._stream = _Budget(writer._stream, 200_000)
    written, exc = _fill(writer)
    message = str(exc)
    assert "\n" not in message and str(writer.mcap_path) in message and "free" in message
    assert writer.disk_full and writer.lost_messages > 0
    kept = written - writer.lost_messages  # the chunk the last write closed (that message included) was dropped
    assert os.path.getsize(writer.mcap_path) <= 200_000
    writer._stream.budget += 20_000
    writer.close()
    assert _indices(tmp_path / "bag") == list(range(kept))
    with open(writer.mcap_path, "rb") as f:  # a complete MCAP file: mcap's reader finds its summary
        summary = make_reader(f).get_summary()
    assert summary is not None and summary.statistics.message_count == kept
    assert open_bag(tmp_path / "bag").truncated is False


def test_no_room_for_the_summary_leaves_the_complete_chunks_readable(tmp_path):
    writer = _writer(tmp_path / "bag")
    writer._stream = _Budget(writer._stream, 200_000)
    written, _ = _fill(writer)
    kept = written - writer.lost_messages
    writer._stream.budget = os.path.getsize(writer.mcap_path)
    with pytest.raises(BagDiskFullError):
        writer.close()
    bag = open_bag(tmp_path / "bag")
    assert bag.truncated and _indices(tmp_path / "bag") == list(range(kept))


def test_on_a_real_small_filesystem(mount_tmpfs):
    small_tmpfs = mount_tmpfs(4)
    writer = _writer(small_tmpfs / "bag")
    written, exc = _fill(writer)
    assert str(small_tmpfs / "bag") in str(exc) and " free" in str(exc)
    kept = written - writer.lost_messages
    writer.close()  # the dropped chunk and the reserve freed the room the summary and metadata.yaml need
    assert (small_tmpfs / "bag" / "metadata.yaml").is_file()
    assert _indices(small_tmpfs / "bag") == list(range(kept))
    # Most of the 4 MiB holds messages: 31 bytes of record head, the payload, 16 bytes of message index each.
    assert kept * (31 + len(_payload(0)) + 16) > 3.5 * 2**20
    assert not (small_tmpfs / "bag" / ".space_reserve").exists() and not open_bag(small_tmpfs / "bag").truncated


def test_free_space_check_before_a_run(tmp_path):
    free = shutil.disk_usage(tmp_path).free
    assert free_bytes(tmp_path / "not" / "yet" / "made") == free_bytes(tmp_path)
    assert expected_bag_bytes(10_000, "pd") < expected_bag_bytes(10_000, "rise_nn")
    assert expected_bag_bytes(0, "pd") > 0  # the fixed part: schemas, summary, logs
    assert check_free_space(tmp_path, 1000, "pd") is None
    too_many = free // 500 + 1  # more than the whole filesystem at the smallest size per sample
    reason = check_free_space(tmp_path, too_many, "pd")
    assert reason is not None and "\n" not in reason and str(tmp_path) in reason and "free" in reason
