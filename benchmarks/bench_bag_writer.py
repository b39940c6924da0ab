#!/usr/bin/env python3
"""Cost of one ``BagWriter.write`` vs mcap's ``Writer.add_message`` on the same records. Not a test.

    source bringup_scripts/env.sh && python benchmarks/bench_bag_writer.py [-n 100000] [--repeat 3]
        [--compression none|zstd|lz4] [--baseline REV]  # REV: also time writer.py as of that git revision

Five topics written in turn (the recorder's pattern), 36-byte (Measurement) and 228-byte (RISE-NN
ControllerState) payloads, default chunk size, no compression unless asked. Prints us per message,
wall and CPU (best of ``--repeat``; the loop itself is included; on a shared machine the CPU figure
is the steadier one), the ratio mcap/ours, and the time of ``close()`` (100k-message bag by default).
"""
from __future__ import annotations

import argparse
import os
import subprocess
import sys
import tempfile
import time
import types
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO / "hdd_tools"))

from mcap.writer import CompressionType, Writer

from hdd_tools.bag import BagWriter, qos_profile

TOPICS = [f"/bench/t{i}" for i in range(5)]
SCHEMA = "float64 y\n"


def _writer_at(rev: str) -> type:
    """BagWriter as of git revision ``rev`` (run as a sibling module of hdd_tools.bag)."""
    src = subprocess.run(["git", "-C", str(REPO), "show", f"{rev}:hdd_tools/hdd_tools/bag/writer.py"],
                         check=True, capture_output=True, text=True).stdout
    module = types.ModuleType("hdd_tools.bag._writer_at_rev")
    module.__package__ = "hdd_tools.bag"
    exec(compile(src, f"{rev}:writer.py", "exec"), module.__dict__)  # our own file
    return module.BagWriter


def _stream(n: int) -> tuple[list[str], list[int]]:
    t0 = 1_700_000_000_000_000_000
    return [TOPICS[i % 5] for i in range(n)], [t0 + i * 10_000 for i in range(n)]


COMPRESSION = {"none": CompressionType.NONE, "zstd": CompressionType.ZSTD, "lz4": CompressionType.LZ4}


class Clock:
    """Wall and CPU time of a block, in us per message."""

    def __init__(self, n: int) -> None:
        self.n = n

    def __enter__(self) -> Clock:
        self.wall, self.cpu = time.perf_counter(), time.process_time()
        return self

    def __exit__(self, *exc: object) -> None:
        self.wall = (time.perf_counter() - self.wall) / self.n * 1e6
        self.cpu = (time.process_time() - self.cpu) / self.n * 1e6


def bench_bag_writer(cls: type, n: int, payload: bytes, tmp: Path, compression: str) -> tuple[Clock, float]:
    """(us per write, s of close) for ``n`` writes."""
    topics, times = _stream(n)
    bag = cls(tmp / f"bag{time.perf_counter_ns()}", compression=None if compression == "none" else compression)
    for topic in TOPICS:
        bag.add_topic(topic, "bench/msg/Y", [qos_profile()], "RIHS01_" + "0" * 64, SCHEMA)
    write = bag.write
    with Clock(n) as per:
        for topic, t in zip(topics, times):
            write(topic, payload, t, t)
    start = time.perf_counter()
    bag.close()
    return per, time.perf_counter() - start


def bench_mcap(n: int, payload: bytes, tmp: Path, compression: str) -> Clock:
    """us per ``Writer.add_message`` for ``n`` messages (same chunk size and compression)."""
    topics, times = _stream(n)
    with open(tmp / f"mcap{time.perf_counter_ns()}.mcap", "wb") as f:
        writer = Writer(f, chunk_size=768 * 1024, compression=COMPRESSION[compression])
        writer.start(profile="ros2")
        sid = writer.register_schema("bench/msg/Y", "ros2msg", SCHEMA.encode())
        ids = {t: writer.register_channel(t, "cdr", sid) for t in TOPICS}
        add = writer.add_message
        with Clock(n) as per:
            for topic, t in zip(topics, times):
                add(channel_id=ids[topic], log_time=t, data=payload, publish_time=t)
        writer.finish()
    return per


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("-n", type=int, default=100_000, help="messages per run")
    parser.add_argument("--repeat", type=int, default=3, help="runs per figure (best is kept)")
    parser.add_argument("--compression", choices=sorted(COMPRESSION), default="none")
    parser.add_argument("--baseline", metavar="REV", help="also time BagWriter of this git revision")
    args = parser.parse_args()
    writers = {"BagWriter": BagWriter}
    if args.baseline:
        writers[f"BagWriter@{args.baseline}"] = _writer_at(args.baseline)
    print(f"python {sys.version.split()[0]}, n={args.n}, compression {args.compression}, "
          f"best of {args.repeat}, load {os.getloadavg()[0]:.2f}")
    with tempfile.TemporaryDirectory(prefix="bench-bag-") as tmp_name:
        tmp = Path(tmp_name)
        for size in (36, 228):
            payload = bytes(range(256))[:size]
            ref = min((bench_mcap(args.n, payload, tmp, args.compression) for _ in range(args.repeat)),
                      key=lambda c: c.wall)
            print(f"payload {size:3d} B: {'mcap Writer.add_message':<22s} {ref.wall:6.2f} us/msg "
                  f"(cpu {ref.cpu:5.2f})")
            for name, cls in writers.items():
                runs = [bench_bag_writer(cls, args.n, payload, tmp, args.compression)
                        for _ in range(args.repeat)]
                per, close_s = min((r[0] for r in runs), key=lambda c: c.wall), min(r[1] for r in runs)
                print(f"{'':14s} {name:<22s} {per.wall:6.2f} us/msg (cpu {per.cpu:5.2f})  "
                      f"mcap/ours x{ref.wall / per.wall:.1f} (cpu x{ref.cpu / per.cpu:.1f})  "
                      f"close() {close_s * 1e3:5.1f} ms")
    return 0


if __name__ == "__main__":
    sys.exit(main())
