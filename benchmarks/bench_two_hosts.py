#!/usr/bin/env python3
"""Lock-step rate and round trip: plant and controller on two "hosts" (network namespaces) against one host.

    source bringup_scripts/env.sh && python benchmarks/bench_two_hosts.py [--samples 20000] [--rounds 3]   # root

Each round runs the same PD step run (separate processes, not recorded) three ways, one after the other:
  same host        the default transports (Fast DDS shared memory between the processes), localhost discovery;
  same host, UDP   FASTDDS_BUILTIN_TRANSPORTS=UDPv4 (what the two hosts use), localhost discovery;
  two hosts        plant and controller in two network namespaces joined by a veth pair, UDPv4, static peers.
Figures: the plant's lock-step rate (samples/s, start-up excluded) and its round trip p50/p99 (measurement
published -> command received). Ratios are taken against "same host" within each round (the 2-core machine is
shared: compare ratios, not rates).
"""
from __future__ import annotations

import argparse
import os
import statistics
import tempfile
from pathlib import Path

from hdd_tools.engine.run_config import build_run_config
from hdd_tools.rostools.graph_runner import run_graph
from hdd_tools.rostools.ros_domain import ensure_own_domain
from hdd_tools.rostools.two_hosts import TwoHosts

LAYOUTS = ("same host", "same host, UDP", "two hosts")


def one_run(layout: str, cfg, out: Path):  # RunConfig -> RunResult
    if layout == "two hosts":
        with TwoHosts(discovery="static") as hosts:
            return run_graph(cfg, out, record=False, timeout=900, wrap=hosts.wrap)
    saved = os.environ.get("FASTDDS_BUILTIN_TRANSPORTS")
    if layout == "same host, UDP":
        os.environ["FASTDDS_BUILTIN_TRANSPORTS"] = "UDPv4"
    try:
        return run_graph(cfg, out, record=False, timeout=900)
    finally:
        os.environ.pop("FASTDDS_BUILTIN_TRANSPORTS", None)
        if saved is not None:
            os.environ["FASTDDS_BUILTIN_TRANSPORTS"] = saved


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--samples", type=int, default=20000)
    parser.add_argument("--rounds", type=int, default=3)
    args = parser.parse_args()
    ensure_own_domain()
    cfg = build_run_config("step", "pd", overrides=[f"num_samples:={args.samples}"])
    results: dict[str, list] = {layout: [] for layout in LAYOUTS}
    with tempfile.TemporaryDirectory(prefix="bench_two_hosts_") as tmp:
        for i in range(args.rounds):
            for layout in LAYOUTS:
                r = one_run(layout, cfg, Path(tmp) / f"{i}_{layout.replace(' ', '_').replace(',', '')}")
                results[layout].append(r)
                print(f"round {i + 1} {layout}: {r.samples_per_second:.0f} samples/s, round trip p50 "
                      f"{r.round_trip_us[0]:.0f} us p99 {r.round_trip_us[1]:.0f} us", flush=True)
    print(f"\nPD step, {args.samples} samples, not recorded, {args.rounds} rounds, {os.cpu_count()} CPUs (medians)")
    print("| layout | lock-step [samples/s] | vs same host | round trip p50 [us] | p99 [us] |\n|---|---|---|---|---|")
    base = [r.samples_per_second for r in results["same host"]]
    for layout in LAYOUTS:
        rates = [r.samples_per_second for r in results[layout]]
        ratio = statistics.median(a / b for a, b in zip(rates, base))
        print(f"| {layout} | {statistics.median(rates):.0f} | {ratio:.2f} | "
              f"{statistics.median(r.round_trip_us[0] for r in results[layout]):.0f} | "
              f"{statistics.median(r.round_trip_us[1] for r in results[layout]):.0f} |")


if __name__ == "__main__":
    main()
