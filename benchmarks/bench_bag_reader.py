#!/usr/bin/env python3
"""hdd_tools.bag.read_series against rosbags (AnyReader + deserialize) on the same bag: times and their ratio.

    source bringup_scripts/env.sh && python benchmarks/bench_bag_reader.py [--bag DIR] [--repeat 5]

Without --bag it writes the synthetic 12,000-message RISE-NN run of the bag tests (tests/bag/conftest.py,
3000 samples, 11 NN weights, 768 KiB chunks) to a temporary directory. Best of --repeat for each reader, run
one after the other. A test asserting read_series <= rosbags would be a timing race on a shared machine, so it is
reported here as a ratio instead (bench_loop.py does the same on the largest bag of its run).
"""
from __future__ import annotations

import argparse
import importlib.util
import sys
import tempfile
from pathlib import Path

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE))

from bench_loop import readers  # benchmarks are scripts, not a package


def synthetic_bag(out: Path) -> Path:
    spec = importlib.util.spec_from_file_location("bag_fixtures", HERE.parent / "tests" / "bag" / "conftest.py")
    fixtures = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(fixtures)  # type: ignore[union-attr]
    fixtures.write_run(out, n=3000, n_weights=11, chunk_size=768 * 1024)
    return out


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--bag", type=Path, help="a recorded bag directory (default: the synthetic run)")
    parser.add_argument("--repeat", type=int, default=5)
    args = parser.parse_args(argv)
    with tempfile.TemporaryDirectory() as tmp:
        bag = args.bag or synthetic_bag(Path(tmp) / "speed")
        res = readers(bag, args.repeat)
    ratio = res["rosbags_s"] / res["read_series_s"]
    print(f"{res['messages']} messages: read_series {res['read_series_s'] * 1e3:.1f} ms, rosbags "
          f"{res['rosbags_s'] * 1e3:.1f} ms (best of {args.repeat}); read_series is {ratio:.1f}x as fast")
    return 0


if __name__ == "__main__":
    sys.exit(main())
