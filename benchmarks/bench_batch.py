#!/usr/bin/env python3
"""The batch engine's speed: samples/s over batch sizes and worker threads, PD and RISE-NN (step, 400 samples).

    source bringup_scripts/env.sh && python benchmarks/bench_batch.py --batch-sizes 1000 4096 --workers 1 2

Wall time and process CPU time (user + sys of all threads) are both reported: on a shared machine the CPU time per
sample is the steadier figure. Each configuration runs once cold (its records' buffers and noise rows not yet made:
a first call) and then --repeat times warm (what a tuner or a sweep calling the engine again sees: records from the
pool, noise rows cached); the best warm wall time is reported beside the cold one.

Each configuration is also run, warm, best of --repeat, in turns with the engine's runs, by the C reference (benchmarks/c_reference: the same
arithmetic as a plain C loop, compiled here with the system's cc) on the same runs and threads, and the engine's
warm rate is printed as a ratio to it ("/ C"): a figure that does not depend on how busy the machine is (with the CPU
times' ratio beside it, steadier still when other processes take the cores: "CPU: C / engine"). Without
a C compiler those columns say why they are empty. The C loop records five fields a sample (y, u, q, q', z); so
does the engine's run compared with it (simulate_batch's ``fields``), and the engine recording every field (all
23, what a caller gets by default) is timed in the same turns ("all fields / C").
"""
from __future__ import annotations

import argparse
import json
import os
import sys
import time

import c_reference
import numpy as np

from hdd_tools.engine.batch_simulator import simulate_batch
from hdd_tools.engine.packing import NOISE_CACHE, pack_runs
from hdd_tools.engine.records import RECORD_POOL
from hdd_tools.engine.run_config import build_run_config

C_FIELDS = ("y", "u", "q", "q_dot", "z")  # what the C reference records


def measure(controller: str, runs: int, samples: int, workers: int, repeat: int) -> dict:
    base = build_run_config("step", controller, overrides=[f"num_samples:={samples}"]).physics()
    batch = [({**base[0], "noise.seed": s}, base[1]) for s in range(runs)]
    RECORD_POOL.release()
    NOISE_CACHE.clear()
    simulate_batch(batch[:4], workers=workers)  # compile / load the kernels outside the timing
    c0, t0 = time.process_time(), time.perf_counter()
    simulate_batch(batch, workers=workers)
    cold_wall, cold_cpu = time.perf_counter() - t0, time.process_time() - c0
    c_run = c_reference_run(batch, controller, workers)
    simulate_batch(batch, workers=workers, fields=C_FIELDS)  # its records' buffer into the pool
    best_wall, best_cpu, best_c, best_all = float("inf"), float("inf"), float("inf"), float("inf")
    best_c_cpu = float("inf")
    for _ in range(repeat):  # the engine and the C reference in turns: both see the same load
        c0, t0 = time.process_time(), time.perf_counter()
        simulate_batch(batch, workers=workers, fields=C_FIELDS)
        best_wall = min(best_wall, time.perf_counter() - t0)
        best_cpu = min(best_cpu, time.process_time() - c0)
        t0 = time.perf_counter()
        simulate_batch(batch, workers=workers)
        best_all = min(best_all, time.perf_counter() - t0)
        if c_run is not None:
            c0, t0 = time.process_time(), time.perf_counter()
            c_run()
            best_c = min(best_c, time.perf_counter() - t0)
            best_c_cpu = min(best_c_cpu, time.process_time() - c0)
    n = runs * samples
    c_rate = n / best_c if c_run is not None else None
    return {"controller": controller, "runs": runs, "samples": samples, "workers": workers,
            "samples_per_s": n / best_wall, "cpu_ns_per_sample": best_cpu / n * 1e9, "wall_s": best_wall,
            "cold_samples_per_s": n / cold_wall, "cold_cpu_ns_per_sample": cold_cpu / n * 1e9,
            "c_samples_per_s": c_rate, "ratio_to_c": n / best_wall / c_rate if c_rate else None,
            "fields": list(C_FIELDS), "all_fields_samples_per_s": n / best_all,
            "all_fields_ratio_to_c": n / best_all / c_rate if c_rate else None,
            "c_cpu_ns_per_sample": best_c_cpu / n * 1e9 if c_rate else None,
            "cpu_ratio_to_c": best_c_cpu / best_cpu if c_rate else None}


def c_reference_run(batch: list, controller: str, workers: int):
    """A call running the C reference on ``batch`` with ``workers`` threads (None without a compiler), warmed
    once. Its packing (validation, noise) is done here, outside the timing: the loop alone."""
    if c_reference.load() is None:
        return None
    packed = pack_runs(batch)
    out = np.empty((5, packed.num_runs, packed.num_samples))

    def run() -> None:
        c_reference.lugre(packed, controller, workers, out)

    run()
    return run


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--batch-sizes", type=int, nargs="+", default=[4096])
    parser.add_argument("--workers", type=int, nargs="+", default=[1, 2])
    parser.add_argument("--samples", type=int, default=400)
    parser.add_argument("--repeat", type=int, default=5)
    parser.add_argument("--json", help="write the rows to this file")
    args = parser.parse_args()
    rows = []
    print(f"load average at start: {os.getloadavg()[0]:.2f}")
    if c_reference.load() is None:
        print(f"C reference skipped: {c_reference.why_not()}")
    print("| controller | runs | workers | samples/s (warm) | CPU ns/sample | C reference samples/s | / C | "
          "all fields / C | C CPU ns/sample | CPU: C / engine | ratio to 5M | samples/s (cold) | CPU ns/sample |\n"
          "|---|---|---|---|---|---|---|---|---|---|---|---|---|")
    for controller in ("pd", "rise_nn"):
        for runs in args.batch_sizes:
            for workers in args.workers:
                r = measure(controller, runs, args.samples, workers, args.repeat)
                rows.append(r)
                c_rate = f"{r['c_samples_per_s'] / 1e6:.2f}M" if r["c_samples_per_s"] else "-"
                ratio = f"{r['ratio_to_c']:.2f}" if r["ratio_to_c"] else "-"
                ratio_all = f"{r['all_fields_ratio_to_c']:.2f}" if r["all_fields_ratio_to_c"] else "-"
                c_cpu = f"{r['c_cpu_ns_per_sample']:.0f} | {r['cpu_ratio_to_c']:.2f}" if r["c_cpu_ns_per_sample"] else "- | -"
                print(f"| {controller} | {runs} | {workers} | {r['samples_per_s'] / 1e6:.2f}M | "
                      f"{r['cpu_ns_per_sample']:.0f} | {c_rate} | {ratio} | {ratio_all} | {c_cpu} | "
                      f"{r['samples_per_s'] / 5e6:.2f} | "
                      f"{r['cold_samples_per_s'] / 1e6:.2f}M | {r['cold_cpu_ns_per_sample']:.0f} |", flush=True)
    print(f"load average at end: {os.getloadavg()[0]:.2f}")
    if args.json:
        with open(args.json, "w", encoding="utf-8") as f:
            json.dump({"command": "python benchmarks/bench_batch.py " + " ".join(sys.argv[1:]),
                       "c_reference": c_reference.why_not() or " ".join(c_reference.FLAGS), "rows": rows,
                       "time": time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime())}, f, indent=1)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
