#!/usr/bin/env python3
"""Peak RSS against run length: a composed recorded run and the scoring of its bag, each in a process of its own.

    source bringup_scripts/env.sh && python benchmarks/bench_memory.py --samples 100000 400000 [--json PATH]

Per N: ``run_scenario.py --composed --scenario step -p num_samples:=N --out DIR`` (plant, controller and recorder in
one process, recording), then ``python -m hdd_tools.analysis.scorer DIR/bag`` (score_bag), each run as a child
whose peak resident set (getrusage of the children, ru_maxrss) is the row. The slope is the least-squares line
through (N, peak RSS) of each kind, in bytes per sample: memory flat in run length is a slope near 0. Not a test.
"""
from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def peak_rss_of(cmd: list[str]) -> tuple[int, float]:
    """(peak RSS in bytes, wall seconds) of ``cmd`` run to completion as a child (its own children included)."""
    t0 = time.perf_counter()
    done = subprocess.run(["/usr/bin/time", "-f", "%M", *cmd], capture_output=True, text=True, check=False)
    wall = time.perf_counter() - t0
    if done.returncode != 0:
        raise SystemExit(f"bench_memory: {' '.join(cmd)} failed ({done.returncode}):\n{done.stderr[-2000:]}")
    return int(done.stderr.strip().splitlines()[-1]) * 1024, wall


def slope(points: list[tuple[int, int]]) -> float:
    """Least-squares bytes per sample through (samples, bytes)."""
    n = len(points)
    mx = sum(x for x, _ in points) / n
    my = sum(y for _, y in points) / n
    sxx = sum((x - mx) ** 2 for x, _ in points)
    return sum((x - mx) * (y - my) for x, y in points) / sxx if sxx else float("nan")


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--samples", type=int, nargs="+", default=[100_000, 400_000])
    parser.add_argument("--json", help="write the rows here")
    args = parser.parse_args()
    if not Path("/usr/bin/time").exists():
        print("bench_memory: /usr/bin/time is missing", file=sys.stderr)
        return 1
    rows = []
    with tempfile.TemporaryDirectory() as tmp:
        for n in args.samples:
            out = Path(tmp) / f"run_{n}"
            run_rss, run_wall = peak_rss_of([sys.executable, str(ROOT / "bringup_scripts" / "run_scenario.py"),
                                             "--composed", "--scenario", "step", "-p", f"num_samples:={n}",
                                             "--out", str(out), "--timeout", "3600"])
            bag = next(p.parent for p in out.rglob("metadata.yaml"))
            score_rss, score_wall = peak_rss_of([sys.executable, "-m", "hdd_tools.analysis.scorer", str(bag),
                                                 "--json"])
            size = sum(f.stat().st_size for f in bag.iterdir())
            rows.append({"samples": n, "run_peak_rss": run_rss, "run_wall_s": run_wall, "score_peak_rss": score_rss,
                         "score_wall_s": score_wall, "bag_bytes": size})
            print(f"N = {n:>10,}: run {run_rss / 2**20:7.0f} MB ({run_wall:6.1f} s), scoring {score_rss / 2**20:7.0f} MB "
                  f"({score_wall:6.1f} s), bag {size / 2**20:7.0f} MB", flush=True)
    if len(rows) > 1:
        for kind in ("run", "score"):
            b = slope([(r["samples"], r[f"{kind}_peak_rss"]) for r in rows])
            print(f"{kind}: {b:.1f} bytes per sample (least squares)")
    if args.json:
        Path(args.json).write_text(json.dumps({"command": "python benchmarks/bench_memory.py " + " ".join(sys.argv[1:]),
                                               "rows": rows, "load": os.getloadavg()}, indent=1))
    return 0


if __name__ == "__main__":
    sys.exit(main())
