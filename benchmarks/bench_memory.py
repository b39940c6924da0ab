#!/usr/bin/env python3
"""Peak RSS against run length: a composed recorded run and the scoring of its bag, each in a process of its own.

    source bringup_scripts/env.sh && python benchmarks/bench_memory.py --samples 100000 400000 [--json PATH]
        [--work-dir DIR [--keep]] [--before OLD.json]

Per N: ``run_scenario.py --composed --scenario step -p num_samples:=N --out DIR --private-domain`` (plant,
controller and recorder in one process, recording), then ``python -m hdd_tools.analysis.scorer DIR/bag --json``
(score_bag), each run as a child whose peak resident set (``/usr/bin/time -f %M``) is the row. The slope is the
least-squares line through (N, peak RSS) of each kind, in bytes per sample: memory flat in run length is a slope
near 0; it is printed and written to the JSON ("slopes_bytes_per_sample"). A row's "samples" is what the bag holds
(ControllerState messages): N, or fewer for a run stopped early (Ctrl-C: the recorder closes the bag). A 1M-sample bag takes about 0.8 GB of disk.

``--work-dir``: record there instead of a temporary directory; a run directory that already holds its bag and
``run_peak.json`` (written after each recording) is scored again without recording it anew, so a long run
recorded earlier (or in the background) becomes a row. ``--keep``: leave the bags there. ``--before``: copy the
rows of an earlier JSON into this one ("before"), e.g. the figures of an older scorer. Not a test.
"""
from __future__ import annotations

import argparse
import json
import os
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

from hdd_tools.bag import open_bag

ROOT = Path(__file__).resolve().parents[1]
CONTROLLER_STATE = "hdd_interfaces/msg/ControllerState"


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


def recorded_run(n: int, out: Path) -> dict[str, Any]:
    """Record the N-sample run into ``out`` (or reuse the one recorded there before): its peak RSS and wall time."""
    done = out / "run_peak.json"
    if done.is_file() and any(out.rglob("metadata.yaml")):
        return dict(json.loads(done.read_text()))
    if out.exists():
        shutil.rmtree(out)
    rss, wall = peak_rss_of([sys.executable, str(ROOT / "bringup_scripts" / "run_scenario.py"), "--composed",
                             "--scenario", "step", "-p", f"num_samples:={n}", "--out", str(out), "--private-domain",
                             "--timeout", str(max(3600, n // 1000))])
    row = {"run_peak_rss": rss, "run_wall_s": wall}
    done.write_text(json.dumps(row))
    return row


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--samples", type=int, nargs="+", default=[100_000, 400_000])
    parser.add_argument("--json", help="write the rows here")
    parser.add_argument("--work-dir", type=Path, help="record the runs here (default: a temporary directory)")
    parser.add_argument("--keep", action="store_true", help="with --work-dir: keep the bags")
    parser.add_argument("--before", type=Path, help="an earlier JSON whose rows to carry as \"before\"")
    args = parser.parse_args()
    if not Path("/usr/bin/time").exists():
        print("bench_memory: /usr/bin/time is missing", file=sys.stderr)
        return 1
    rows = []
    with tempfile.TemporaryDirectory() as tmp:
        work = args.work_dir or Path(tmp)
        work.mkdir(parents=True, exist_ok=True)
        for n in args.samples:
            out = work / f"run_{n}"
            run = recorded_run(n, out)
            bag = next(p.parent for p in out.rglob("metadata.yaml"))
            samples = next(t.count for t in open_bag(bag).topics.values() if t.type == CONTROLLER_STATE)
            score_rss, score_wall = peak_rss_of([sys.executable, "-m", "hdd_tools.analysis.scorer", str(bag),
                                                 "--json"])
            size = sum(f.stat().st_size for f in bag.iterdir())
            rows.append({"samples": samples, "num_samples": n, **run, "score_peak_rss": score_rss, "score_wall_s": score_wall,
                         "bag_bytes": size})
            print(f"N = {samples:>10,}: run {run['run_peak_rss'] / 2**20:7.0f} MB ({run['run_wall_s']:6.1f} s), scoring "
                  f"{score_rss / 2**20:7.0f} MB ({score_wall:6.1f} s), bag {size / 2**20:7.0f} MB", flush=True)
            if not args.keep:
                shutil.rmtree(out, ignore_errors=True)
    slopes = {}
    if len(rows) > 1:
        for kind in ("run", "score"):
            slopes[kind] = slope([(r["samples"], r[f"{kind}_peak_rss"]) for r in rows])
            print(f"{kind}: {slopes[kind]:.1f} bytes per sample (least squares)")
    if args.json:
        doc: dict[str, Any] = {"command": "python benchmarks/bench_memory.py " + " ".join(sys.argv[1:]),
                               "rows": rows, "slopes_bytes_per_sample": slopes, "load": os.getloadavg()}
        if args.before:
            before = json.loads(args.before.read_text())
            doc["before"] = {"command": before.get("command"), "rows": before.get("rows", []),
                             "slopes_bytes_per_sample": {kind: slope([(r["samples"], r[f"{kind}_peak_rss"])
                                                                      for r in before.get("rows", [])])
                                                         for kind in ("run", "score")}}
        Path(args.json).write_text(json.dumps(doc, indent=1))
    return 0


if __name__ == "__main__":
    sys.exit(main())
