#!/usr/bin/env python3
"""The loop's lock-step rate with the live view off and on (a Foxglove client subscribed to every channel).

    source bringup_scripts/env.sh && python benchmarks/bench_live_view.py [--samples 20000] [--rounds 3]
        [--rate 200] [--no-record] [--composed] [--channels all|plot]

Each round runs the same PD step run twice, one after the other: without a live view, then with
`ros2 run hdd_tools live_view` and a client (hdd_tools.rostools.live_view.ws_client) subscribed to the five loop
channels and the plot page's channel for the whole run. The figure is the plant's lock-step rate (samples/s, start-up
excluded), and the live view's own CPU use during the run with it (a steadier measure of its cost than the rate on
a shared machine); the ratio on/off is taken within each round (the 2-core machine is shared: compare ratios, not rates).
Target (issue 16): the rate drops by at most 10 %, i.e. on/off >= 0.90.
"""
from __future__ import annotations

import argparse
import os
import statistics
import tempfile
import threading
import time
from pathlib import Path

from hdd_tools.engine.run_config import build_run_config
from hdd_tools.rostools.graph_runner import RunFailed, run_graph
from hdd_tools.rostools.live_view.channels import LOOP_TYPES, PLOT_TOPIC
from hdd_tools.rostools.live_view.launch import start_live_view
from hdd_tools.rostools.live_view.ws_client import FoxgloveClient
from hdd_tools.rostools.ros_domain import ensure_own_domain


def cpu_seconds(pid: int) -> float:
    """User + system CPU time of a process so far [s] (/proc/<pid>/stat)."""
    with open(f"/proc/{pid}/stat", encoding="ascii") as f:
        fields = f.read().rsplit(")", 1)[1].split()
    return (int(fields[11]) + int(fields[12])) / os.sysconf("SC_CLK_TCK")


def one_run(cfg, out: Path, record: bool, composed: bool) -> float:  # noqa: ANN001 - a RunConfig
    if composed:
        from hdd_tools.rostools.composed import run_composed

        return run_composed(cfg, out, record=record, timeout=300, quiet=True).samples_per_second
    return run_graph(cfg, out, record=record, timeout=300).samples_per_second


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--samples", type=int, default=20000)
    parser.add_argument("--rounds", type=int, default=3)
    parser.add_argument("--rate", type=float, default=200.0, help="live view display rate [Hz]")
    parser.add_argument("--no-record", action="store_true", help="runs without the recorder")
    parser.add_argument("--channels", choices=("all", "plot"), default="all",
                        help="what the client subscribes to: every channel, or the plot page's only (%(default)s)")
    parser.add_argument("--composed", action="store_true", help="loop nodes composed in one process")
    args = parser.parse_args()
    ensure_own_domain()
    cfg = build_run_config("step", "pd", overrides=[f"num_samples:={args.samples}"])
    rows = []
    with tempfile.TemporaryDirectory(prefix="bench_live_view_") as tmp:
        for i in range(args.rounds):
            try:
                off = one_run(cfg, Path(tmp) / f"off{i}", not args.no_record, args.composed)
            except RunFailed as exc:  # e.g. a recorder that missed the start (not the live view's doing: it is off)
                print(f"round {i + 1}: the run without live view failed ({exc}); round skipped", flush=True)
                continue
            live = start_live_view(Path(tmp) / f"live{i}.log", ["--port", "0", "--http-port", "-1",
                                                               "--rate", str(args.rate)])
            stop = threading.Event()
            counts: dict[str, int] = {}
            try:
                with FoxgloveClient(live.ws_url) as client:
                    client.subscribe([*LOOP_TYPES, PLOT_TOPIC] if args.channels == "all" else [PLOT_TOPIC])

                    def pump() -> None:
                        while not stop.is_set():
                            client.pump(0.2)
                            client.messages.clear() if len(client.messages) > 100000 else None

                    pumper = threading.Thread(target=pump)
                    pumper.start()
                    try:
                        stop.wait(0.5)  # the subscriptions reach the node (it syncs every 50 ms)
                        cpu0, t0 = cpu_seconds(live.popen.pid), time.monotonic()
                        on = one_run(cfg, Path(tmp) / f"on{i}", not args.no_record, args.composed)
                        cpu = (cpu_seconds(live.popen.pid) - cpu0) / (time.monotonic() - t0)
                    finally:
                        stop.set()
                        pumper.join()
                    for m in client.messages:
                        counts[m.topic] = counts.get(m.topic, 0) + 1
            finally:
                live.stop()
            rows.append((off, on, on / off, cpu))
            print(f"round {i + 1}: off {off:.0f} samples/s, on {on:.0f} samples/s, on/off {on / off:.3f}, "
                  f"{sum(counts.values())} messages received by the client, live view CPU {100 * cpu:.0f} % of a core",
                  flush=True)
    layout = "composed" if args.composed else "separate processes"
    print(f"\n{layout}, {'recorded' if not args.no_record else 'not recorded'}, client on {args.channels} channels, "
          f"{args.samples} samples, "
          f"display rate {args.rate:g} Hz, {os.cpu_count()} CPUs")
    print("| round | live view off [samples/s] | on [samples/s] | on/off | live view CPU [% of a core] |\n"
          "|---|---|---|---|---|")
    for i, (off, on, ratio, cpu) in enumerate(rows, start=1):
        print(f"| {i} | {off:.0f} | {on:.0f} | {ratio:.3f} | {100 * cpu:.0f} |")
    print(f"| median | {statistics.median(r[0] for r in rows):.0f} | {statistics.median(r[1] for r in rows):.0f} | "
          f"{statistics.median(r[2] for r in rows):.3f} | {100 * statistics.median(r[3] for r in rows):.0f} |")


if __name__ == "__main__":
    main()
