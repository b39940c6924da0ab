#!/usr/bin/env python3
"""The composed loop's rate with a Foxglove client watching through the live view, and without.

    source bringup_scripts/env.sh && python benchmarks/bench_live_view_composed.py [--samples 400000] [--rounds 3]

Composed mode (plant, controller and recorder in one process, the loop topics intra-process) is where a reader
outside the process costs most: before the display mirrors, a live view watching made the process publish every
loop topic on DDS as well. Each round makes two whole recorded PD runs one after the other, in an order that
alternates between rounds: one with a client subscribed to every channel of `ros2 run hdd_tools live_view`, one
with the client connected but subscribed to nothing (so the live view reads no mirror). The client runs in a
child process of its own, as a viewer would, so that it does not share this process's interpreter with the loop.
Printed per round: each run's samples/s (from the plant's own count) and the ratio on/off; then the median
ratio. Whole runs, not windows: composed mode runs in this process. Rates on this shared VM swing between runs,
so compare within a round, and repeat.
"""
from __future__ import annotations

import argparse
import os
import statistics
import subprocess
import sys
import tempfile
from pathlib import Path

from hdd_tools.engine.run_config import build_run_config
from hdd_tools.rostools.composed import run_composed
from hdd_tools.rostools.live_view.channels import LOOP_TYPES, PLOT_TOPIC
from hdd_tools.rostools.live_view.launch import start_live_view
from hdd_tools.rostools.ros_domain import ensure_own_domain

# The viewer: connects, subscribes to every channel (or none), reads frames until stdin closes.
VIEWER = """
import sys, threading
from hdd_tools.rostools.live_view.ws_client import FoxgloveClient
url, topics = sys.argv[1], sys.argv[2:]
stop = threading.Event()
threading.Thread(target=lambda: (sys.stdin.read(), stop.set()), daemon=True).start()
with FoxgloveClient(url) as client:
    client.wait_for(lambda: all(t in client.channels for t in topics), "advertisement")
    if topics:
        client.subscribe(topics)
    print("subscribed", flush=True)
    received = 0
    while not stop.is_set():
        client.pump(0.1)
        received += len(client.messages)
        client.messages.clear()
print("received", received, flush=True)
"""


def one_run(samples: int, tmp: Path, url: str, watch: bool, name: str) -> tuple[float, int]:
    topics = [*LOOP_TYPES, PLOT_TOPIC] if watch else []
    viewer = subprocess.Popen([sys.executable, "-c", VIEWER, url, *topics], stdin=subprocess.PIPE,
                              stdout=subprocess.PIPE, text=True)
    try:
        assert viewer.stdout.readline().strip() == "subscribed"
        cfg = build_run_config("step", "pd", overrides=[f"num_samples:={samples}"])
        result = run_composed(cfg, tmp / name, record=True, timeout=600, quiet=True)
    finally:
        out, _ = viewer.communicate("", timeout=60)
    received = int(out.split()[-1]) if out.strip() else 0
    return result.samples_per_second, received


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--samples", type=int, default=400000, help="samples per run (%(default)s)")
    parser.add_argument("--rounds", type=int, default=3, help="rounds of one run watched and one not (%(default)s)")
    args = parser.parse_args()
    ensure_own_domain()
    load0 = os.getloadavg()[0]
    ratios = []
    with tempfile.TemporaryDirectory(prefix="bench_live_view_composed_") as tmp_name:
        tmp = Path(tmp_name)
        live = start_live_view(tmp / "live_view.log", ["--port", "0", "--http-port", "-1"])
        try:
            print("| round | order | off [samples/s] | on [samples/s] | on/off | client messages (on) |\n"
                  "|---|---|---|---|---|---|")
            for r in range(args.rounds):
                order = (False, True) if r % 2 == 0 else (True, False)
                rates: dict[bool, float] = {}
                got = 0
                for watch in order:
                    rates[watch], n = one_run(args.samples, tmp, live.ws_url, watch, f"r{r}_{int(watch)}")
                    got = n if watch else got
                ratios.append(rates[True] / rates[False])
                print(f"| {r + 1} | {'off, on' if order[0] is False else 'on, off'} | {rates[False]:.0f} | "
                      f"{rates[True]:.0f} | {ratios[-1]:.3f} | {got} |", flush=True)
        finally:
            live.stop()
    print(f"\nmedian on/off {statistics.median(ratios):.3f} over {args.rounds} rounds of {args.samples} samples "
          f"(composed PD, recording); load average {load0:.1f} -> {os.getloadavg()[0]:.1f}, {os.cpu_count()} CPUs")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
