#!/usr/bin/env python3
"""Samples per second of the in-process simulator and of the node graph, in one run on this machine.

    source bringup_scripts/env.sh && python benchmarks/bench_simulator.py [--samples 20000] [--no-graph]

Prints one line per measurement and the ratio graph / in-process. Not a test: speed is reported, not asserted.
"""
from __future__ import annotations

import argparse
import tempfile
import time
from pathlib import Path

from hdd_tools.rostools.graph_runner import run_graph
from hdd_tools.rostools.ros_domain import ensure_own_domain
from hdd_tools.engine.run_config import build_run_config
from hdd_tools.engine.simulator import simulate


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--samples", type=int, default=20000)
    parser.add_argument("--no-graph", action="store_true")
    args = parser.parse_args()
    ensure_own_domain()
    for controller in ("pd", "rise_nn"):
        cfg = build_run_config("step", controller, overrides=[f"num_samples:={args.samples}"])
        # Load the compiled kernels outside the timing: the first call of a process loads them from numba's cache,
        # which the first controller measured would otherwise carry.
        simulate(*build_run_config("step", controller, overrides=["num_samples:=10"]).physics())
        t0 = time.perf_counter()
        simulate(*cfg.physics())
        sim_rate = args.samples / (time.perf_counter() - t0)
        line = f"{controller:8s} in-process {sim_rate:9.0f} samples/s"
        if not args.no_graph:
            with tempfile.TemporaryDirectory() as tmp:
                result = run_graph(cfg, Path(tmp) / "run", record=True, timeout=600)
            line += (f" | node graph (3 processes, recording) {result.samples_per_second:7.0f} samples/s"
                     f" | ratio {result.samples_per_second / sim_rate:.3f}")
        print(line, flush=True)


if __name__ == "__main__":
    main()
