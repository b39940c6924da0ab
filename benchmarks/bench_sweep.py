#!/usr/bin/env python3
"""Samples per second of a Monte-Carlo sweep on an embedded Dask LocalCluster with 1 and 2 workers, same sweep.

    source bringup_scripts/env.sh && python benchmarks/bench_sweep.py
    source bringup_scripts/env.sh && python benchmarks/bench_sweep.py --seeds 40 --workers 1 2 --repeat 3 \
        --batch-size 300 [--json out.json]

The sweep: step scenario, PD and RISE-NN, noise seeds 1..S x inertia error -0.5:0.8:5 x gain scale 0.8:1.2:3
(600 samples a run by default). Every worker count runs the same tasks (same batch size, default: a quarter of
the runs of each controller, so 8 tasks), after a warm-up of every worker (kernels loaded), best of ``repeat``
sweeps on one cluster. samples/s = runs x samples / wall seconds from the first task submitted to the last result;
``cpu/s`` is the same over the workers' CPU seconds (steadier on a shared machine); ``speed-up`` is the wall
rate over the 1-worker rate of this run. Each sweep's table is checked to equal the first's, bit for bit. Not a
test: speed is reported, not asserted.
"""
from __future__ import annotations

import argparse
import json
import math
import os
import resource
import sys
import time

from hdd_tools.evaluation.sweep.plan import SweepPlan, parse_axis
from hdd_tools.evaluation.sweep.results import same_results
from hdd_tools.evaluation.sweep.runner import dask_client, run_sweep


def _cpu_seconds() -> float:
    usage = resource.getrusage(resource.RUSAGE_SELF)
    return usage.ru_utime + usage.ru_stime


def measure(plan: SweepPlan, workers: int, batch_size: int, repeat: int, reference) -> dict:  # noqa: ANN001
    best: dict = {}
    with dask_client(None, workers) as client:
        for _ in range(repeat):
            cpu0 = sum(client.run(_cpu_seconds).values())
            result = run_sweep(plan, client, batch_size, progress=False)
            cpu = sum(client.run(_cpu_seconds).values()) - cpu0
            if reference[0] is None:
                reference[0] = result.table
            elif not same_results(result.table, reference[0]):
                raise SystemExit(f"bench_sweep: {workers} worker(s) gave other results than the first sweep")
            rate = result.samples / result.wall_time
            if not best or rate > best["samples_per_s"]:
                best = {"workers": result.workers, "runs": result.table.num_rows, "samples": result.samples,
                        "tasks": result.tasks, "wall_s": result.wall_time, "samples_per_s": rate,
                        "cpu_s": cpu, "samples_per_cpu_s": result.samples / cpu if cpu > 0 else math.nan}
    return best


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--seeds", type=int, default=20)
    p.add_argument("--samples", type=int, default=600)
    p.add_argument("--workers", type=int, nargs="+", default=[1, 2])
    p.add_argument("--repeat", type=int, default=3)
    p.add_argument("--batch-size", type=int, help="runs per task (default: a quarter of each controller's runs)")
    p.add_argument("--json", help="also write the rows as JSON here")
    args = p.parse_args(argv)
    plan = SweepPlan(seeds=tuple(range(1, args.seeds + 1)),
                     axes=(parse_axis("inertia_error", "-0.5:0.8:5"), parse_axis("gain_scale", "0.8:1.2:3")),
                     overrides=(f"num_samples:={args.samples}",))
    runs = len(plan.runs())
    batch = args.batch_size or math.ceil(runs / len(plan.controllers) / 4)
    print(f"sweep: {runs} runs x {args.samples} samples, batch {batch}, best of {args.repeat}; "
          f"load average {os.getloadavg()[0]:.2f} before", file=sys.stderr)
    reference = [None]
    rows = [measure(plan, w, batch, args.repeat, reference) for w in args.workers]
    base = next((r["samples_per_s"] for r in rows if r["workers"] == 1), rows[0]["samples_per_s"])
    lines = ["| workers | runs | samples | tasks | wall [s] | samples/s | speed-up | worker CPU [s] | samples/cpu-s |",
             "|---|---|---|---|---|---|---|---|---|"]
    for r in rows:
        r["speed_up"] = r["samples_per_s"] / base
        lines.append(f"| {r['workers']} | {r['runs']} | {r['samples']} | {r['tasks']} | {r['wall_s']:.2f} | "
                     f"{r['samples_per_s']:,.0f} | {r['speed_up']:.2f} | {r['cpu_s']:.2f} | "
                     f"{r['samples_per_cpu_s']:,.0f} |")
    print("\n".join(lines))
    print(f"load average {os.getloadavg()[0]:.2f} after; every sweep's table equal to the first's", file=sys.stderr)
    if args.json:
        with open(args.json, "w", encoding="utf-8") as fh:
            json.dump({"args": vars(args), "rows": rows, "time": time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime()),
                       "table": "\n".join(lines)}, fh, indent=1)
    return 0


if __name__ == "__main__":
    sys.exit(main())
