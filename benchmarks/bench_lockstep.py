#!/usr/bin/env python3
"""The two-process lock-step against the bare two-process ping-pong, alternated in rounds, in one run.

    source bringup_scripts/env.sh && python benchmarks/bench_lockstep.py --rounds 5

bench_loop.py measures each configuration once; on this shared VM one measurement moves by +-5-10 % with what else
runs, and drifts over tens of seconds. Here the ping-pong (std_msgs/Float64 objects, reliable, the target's limit)
runs before and after every lock-step run (PD, then RISE-NN, no recorder): each lock-step is divided by the mean of
the two ping-pongs around it, so a drift during the round does not favour either side. The median over the rounds
is the figure. Uses bench_loop.py's own ping_pong and lock_step.
"""
from __future__ import annotations

import argparse
import json
import os
import statistics
import sys
import tempfile
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
import bench_loop  # the benchmark next to this one


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--rounds", type=bench_loop.positive_int, default=5)
    parser.add_argument("--samples", type=bench_loop.positive_int, default=20000, help="lock-step samples per run (%(default)s)")
    parser.add_argument("--round-trips", type=bench_loop.positive_int, default=8000, help="ping-pong round trips (%(default)s)")
    parser.add_argument("--json", help="write the rounds to this file")
    args = parser.parse_args()
    from hdd_tools.rostools.ros_domain import ensure_own_domain

    ensure_own_domain()
    print(f"load average at start: {os.getloadavg()[0]:.2f}")
    print("| round | ping-pong before / between / after [rt/s] | PD [samples/s] | PD / ping-pong | RISE-NN [samples/s] | "
          "RISE-NN / ping-pong |\n|---|---|---|---|---|---|")
    rounds = []

    def ping_pong() -> float:
        return bench_loop.ping_pong("two_process", "reliable", args.round_trips)["round_trips_per_s"]

    with tempfile.TemporaryDirectory() as tmp:
        pp_before = ping_pong()
        for r in range(args.rounds):
            row = {"ping_pong": [pp_before]}
            for controller in ("pd", "rise_nn"):
                res = bench_loop.lock_step("two_process", controller, args.samples, False, Path(tmp) / str(r))
                row[controller] = res["samples_per_s"]
                row["ping_pong"].append(ping_pong())  # after this run: before the next one
            pp_before = row["ping_pong"][-1]
            before, between, after = row["ping_pong"]
            row["pd_ratio"] = row["pd"] / ((before + between) / 2)
            row["rise_nn_ratio"] = row["rise_nn"] / ((between + after) / 2)
            rounds.append(row)
            print(f"| {r + 1} | {before:,.0f} / {between:,.0f} / {after:,.0f} | {row['pd']:,.0f} | "
                  f"{row['pd_ratio']:.3f} | {row['rise_nn']:,.0f} | {row['rise_nn_ratio']:.3f} |", flush=True)
    for controller in ("pd", "rise_nn"):
        ratios = sorted(row[f"{controller}_ratio"] for row in rounds)
        print(f"{controller}: per-round ratio median {statistics.median(ratios):.3f}, range "
              f"{ratios[0]:.3f}-{ratios[-1]:.3f}, rounds >= 0.90: {sum(x >= 0.9 for x in ratios)}/{len(ratios)}")
    print(f"load average at end: {os.getloadavg()[0]:.2f}")
    if args.json:
        Path(args.json).write_text(json.dumps(rounds, indent=1), encoding="utf-8")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
