#!/usr/bin/env python3
"""Scores without records against scores from records, on the LuGre plant, in turns in one process.

    source bringup_scripts/env.sh && python benchmarks/bench_online_scores.py [--json out.json]

Two workloads, each timed on both paths alternately (records, online, records, online, ...), best of --repeat
after one untimed turn of each (kernels loaded, record buffers pooled):

- a tuner generation: tuner.evaluate_population of --popsize RISE-NN candidates around Table 1 on every default
  scenario at full length (online=True: analysis.online_scores; online=False: the recorded tuner.COST_FIELDS
  scored by run_metrics);
- a LuGre sweep batch: sweep.tasks.run_batch of --sweep-runs step runs (seeds x gain scales, both controllers),
  online and from its records.

The figure is each workload's ratio records / online (> 1: online is faster), wall and process CPU, measured in the
same minute, so it does not depend on how busy the machine is.
"""
from __future__ import annotations

import argparse
import json
import os
import sys
import time
from collections.abc import Callable

import numpy as np


def timed(fn: Callable[[], object]) -> tuple[float, float]:
    c0, t0 = time.process_time(), time.perf_counter()
    fn()
    return time.perf_counter() - t0, time.process_time() - c0


def alternate(paths: dict[str, Callable[[], object]], repeat: int) -> dict[str, dict[str, float]]:
    for fn in paths.values():  # untimed: compile / load, fill the pools
        fn()
    best = {name: {"wall_s": float("inf"), "cpu_s": float("inf")} for name in paths}
    for _ in range(repeat):
        for name, fn in paths.items():
            wall, cpu = timed(fn)
            best[name]["wall_s"] = min(best[name]["wall_s"], wall)
            best[name]["cpu_s"] = min(best[name]["cpu_s"], cpu)
    return best


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--popsize", type=int, default=42, help="candidates of the generation (%(default)s)")
    parser.add_argument("--sweep-runs", type=int, default=1024, help="runs of the sweep batch (%(default)s)")
    parser.add_argument("--repeat", type=int, default=3)
    parser.add_argument("--json", help="also write the rows as JSON here")
    args = parser.parse_args()
    if args.popsize < 1 or args.sweep_runs < 2 or args.repeat < 1:
        parser.error("--popsize and --repeat must be >= 1, --sweep-runs >= 2")

    from hdd_tools.experiments import tuner
    from hdd_tools.experiments.sweep.plan import SweepPlan, parse_axis
    from hdd_tools.experiments.sweep.tasks import run_batch

    rng = np.random.default_rng(1)
    x0 = tuner.to_x("rise_nn", tuner.TABLE1["rise_nn"])
    population = [tuner.to_gains("rise_nn", x0 + rng.normal(0.0, 0.05, x0.size)) for _ in range(args.popsize)]
    seeds = max(1, args.sweep_runs // 4)
    plan = SweepPlan(scenario="step", seeds=tuple(range(1, seeds + 1)), axes=(parse_axis("gain_scale", "0.9,1.1"),))
    specs = plan.runs()
    load = os.getloadavg()[0]
    rows = []
    for workload, paths in (
        (f"tuner generation: {args.popsize} RISE-NN candidates x {len(tuner.DEFAULT_SCENARIOS)} scenarios, full length",
         {"records": lambda: tuner.evaluate_population("rise_nn", population, full_length=True, online=False),
          "online": lambda: tuner.evaluate_population("rise_nn", population, full_length=True)}),
        (f"LuGre sweep batch: {len(specs)} step runs (PD and RISE-NN)",
         {"records": lambda: run_batch("step", specs, online=False),
          "online": lambda: run_batch("step", specs, online=True)}),
    ):
        best = alternate(paths, args.repeat)
        rows.append({"workload": workload, **{f"{p}_{k}": v for p, b in best.items() for k, v in b.items()},
                     "ratio_wall": best["records"]["wall_s"] / best["online"]["wall_s"],
                     "ratio_cpu": best["records"]["cpu_s"] / best["online"]["cpu_s"]})
    print(f"best of {args.repeat}, paths in turns; load average {load:.2f} at start, {os.getloadavg()[0]:.2f} at end\n")
    print("| workload | records wall [s] | online wall [s] | records / online (wall) | records / online (CPU) |")
    print("|---|---|---|---|---|")
    for r in rows:
        print(f"| {r['workload']} | {r['records_wall_s']:.3f} | {r['online_wall_s']:.3f} | {r['ratio_wall']:.2f} | "
              f"{r['ratio_cpu']:.2f} |")
    if args.json:
        with open(args.json, "w", encoding="utf-8") as fh:
            json.dump({"command": "python benchmarks/bench_online_scores.py " + " ".join(sys.argv[1:]),
                       "load_average": load, "rows": rows}, fh, indent=1)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
