#!/usr/bin/env python3
"""The main job's time with fresh nodes per run against nodes started once (hdd_tools.rostools.managed_graph).

    source bringup_scripts/env.sh && python benchmarks/bench_main_job.py --runs 8

Runs the first --runs study runs (all 32 without it) twice, in alternating order per round (fresh, once; then
once, fresh), each into its own folder, every bag made anew (--force), and prints the wall time of each and their
ratio. The ratio within one round is the figure: the absolute times follow the machine's load.
"""
from __future__ import annotations

import argparse
import os
import tempfile
import time
from pathlib import Path

from hdd_tools.experiments.study import run_study, study_configs
from hdd_tools.rostools.ros_domain import ensure_own_domain


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--runs", type=int, default=None, help="the first N study runs (default: all)")
    parser.add_argument("--rounds", type=int, default=1)
    args = parser.parse_args()
    ensure_own_domain("bench_main_job")
    runs = study_configs()
    runs = runs[:args.runs] if args.runs else runs
    samples = sum(r.cfg.num_samples for r in runs)
    print(f"{len(runs)} runs, {samples} samples; load average at start: {os.getloadavg()[0]:.2f}")
    with tempfile.TemporaryDirectory(prefix="bench_main_job_") as tmp:
        for r in range(args.rounds):
            times = {}
            for once in ((False, True) if r % 2 == 0 else (True, False)):
                out = Path(tmp) / f"round{r}_{'once' if once else 'fresh'}"
                t0 = time.perf_counter()
                run_study(out, runs=runs, force=True, progress=lambda _m: None, nodes_once=once)
                times[once] = time.perf_counter() - t0
            print(f"round {r + 1}: fresh nodes per run {times[False]:.1f} s, nodes started once {times[True]:.1f} s, "
                  f"ratio once/fresh {times[True] / times[False]:.3f}")
    print(f"load average at end: {os.getloadavg()[0]:.2f}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
