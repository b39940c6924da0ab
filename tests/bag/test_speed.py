"""read_series must be at least as fast as rosbags deserialising the same bag."""

from __future__ import annotations

import time
from pathlib import Path
from types import SimpleNamespace

from hdd_tools.bag import read_series


def test_read_series_not_slower_than_rosbags(tmp_path: Path, synth: SimpleNamespace) -> None:
    from rosbags.highlevel import AnyReader

    bag_dir = tmp_path / "speed"
    synth.write_run(bag_dir, n=3000, n_weights=11, chunk_size=768 * 1024)  # 12k messages
    start = time.perf_counter()
    series = read_series(bag_dir)
    ours = time.perf_counter() - start
    start = time.perf_counter()
    with AnyReader([bag_dir]) as reader:
        decoded = [reader.deserialize(raw, c.msgtype) for c, _t, raw in reader.messages()]
    theirs = time.perf_counter() - start
    assert sum(len(s["sample"]) for s in series.values()) == len(decoded) == 12000
    assert ours <= theirs, f"read_series {ours:.3f}s vs rosbags {theirs:.3f}s"
