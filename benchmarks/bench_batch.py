#!/usr/bin/env python3
"""Plant samples per second of the batch simulator (simulate_batch) per controller, batch size and workers.

    source bringup_scripts/env.sh && python benchmarks/bench_batch.py
    source bringup_scripts/env.sh && python benchmarks/bench_batch.py --batch-sizes 1000 4096 8192 \
        --workers 1 2 --samples 400 --repeat 3 [--chunks 2048 4096] [--controllers pd rise_nn]
    # another version for a before/after table (its simulate_batch(runs, workers=) is called, chunk= only if given):
    git show REV:hdd_tools/hdd_tools/batch_simulator.py > /tmp/batch_before.py
    python benchmarks/bench_batch.py --module /tmp/batch_before.py

Each row: step scenario, ``runs`` runs differing in noise.seed, ``samples`` samples each, best of ``repeat`` calls
(one warm-up call per row first). samples/s = runs * samples / wall seconds; ``ratio`` is that over the issue-5
target of 1,000,000 samples/s; ``cpu/s`` is the same over CPU seconds (this process + its forked workers), steadier
than wall time when the shared machine is busy (with workers=1 the two agree on an idle machine). Not a test: speed
is reported, not asserted.
"""
from __future__ import annotations

import argparse
import importlib.util
import os
import resource
import sys
import time

from hdd_tools.engine.batch_simulator import DEFAULT_CHUNK, DEFAULT_CHUNK_NN, simulate_batch
from hdd_tools.engine.run_config import build_run_config

TARGET = 1_000_000


def _cpu() -> float:
    """CPU seconds of this process and its waited-for children (the forked workers)."""
    own, kids = resource.getrusage(resource.RUSAGE_SELF), resource.getrusage(resource.RUSAGE_CHILDREN)
    return own.ru_utime + own.ru_stime + kids.ru_utime + kids.ru_stime


def measure(sim, controller: str, runs: int, samples: int, workers: int, chunk: int | None,  # noqa: ANN001
            repeat: int) -> dict:
    base = build_run_config("step", controller, overrides=[f"num_samples:={samples}"]).physics()
    batch = [({**base[0], "noise.seed": s}, base[1]) for s in range(runs)]
    kw = {} if chunk is None else {"chunk": chunk}
    sim(batch[: min(runs, 64)], workers=1, **kw)  # imports, caches
    wall = cpu = float("inf")
    for _ in range(repeat):
        c0, t0 = _cpu(), time.perf_counter()
        sim(batch, workers=workers, **kw)
        wall, cpu = min(wall, time.perf_counter() - t0), min(cpu, _cpu() - c0)
    total = runs * samples
    return {"wall_s": wall, "samples_per_s": total / wall, "cpu_samples_per_s": total / cpu}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--batch-sizes", type=int, nargs="+", default=[1000, 4096, 8192], metavar="RUNS")
    parser.add_argument("--workers", type=int, nargs="+", default=[1, 2])
    parser.add_argument("--controllers", nargs="+", default=["pd", "rise_nn"], choices=["pd", "rise_nn"])
    parser.add_argument("--samples", type=int, default=400, help="samples per run")
    parser.add_argument("--chunks", type=int, nargs="+", default=[None],
                        help=f"runs per chunk to compare (default: simulate_batch's, {DEFAULT_CHUNK} for PD, "
                             f"{DEFAULT_CHUNK_NN} for RISE-NN)")
    parser.add_argument("--repeat", type=int, default=3)
    parser.add_argument("--module", help="time simulate_batch of this batch_simulator.py instead of the installed")
    args = parser.parse_args()
    sim = simulate_batch
    if args.module:
        spec = importlib.util.spec_from_file_location("batch_simulator_under_test", args.module)
        mod = sys.modules[spec.name] = importlib.util.module_from_spec(spec)  # type: ignore[union-attr,arg-type]
        spec.loader.exec_module(mod)  # type: ignore[union-attr]
        sim = mod.simulate_batch
        print(f"simulate_batch from {args.module}")
    print(f"load average before: {' '.join(f'{x:.2f}' for x in os.getloadavg())}")
    print(f"{'controller':10s} {'runs':>6s} {'workers':>7s} {'chunk':>6s} {'wall s':>8s} {'samples/s':>11s} "
          f"{'ratio':>6s} {'cpu/s':>11s}")
    for controller in args.controllers:
        for runs in args.batch_sizes:
            for workers in args.workers:
                for chunk in args.chunks:
                    r = measure(sim, controller, runs, args.samples, workers, chunk, args.repeat)
                    default = "-" if args.module else str(DEFAULT_CHUNK_NN if controller == "rise_nn" else DEFAULT_CHUNK)
                    chunk_text = default if chunk is None else str(chunk)
                    print(f"{controller:10s} {runs:6d} {workers:7d} {chunk_text:>6s} {r['wall_s']:8.3f} "
                          f"{r['samples_per_s']:11,.0f} {r['samples_per_s'] / TARGET:6.2f} "
                          f"{r['cpu_samples_per_s']:11,.0f}", flush=True)
    print(f"load average after: {' '.join(f'{x:.2f}' for x in os.getloadavg())}")


if __name__ == "__main__":
    main()
