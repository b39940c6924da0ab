#!/usr/bin/env python3
"""Samples per second of a Monte-Carlo sweep on an embedded Dask LocalCluster with 1 and 2 workers, same sweep.

    source bringup_scripts/env.sh && python benchmarks/bench_sweep.py
    source bringup_scripts/env.sh && python benchmarks/bench_sweep.py --seeds 40 --workers 1 2 --repeat 3 \
        --batch-size 300 [--json out.json]
    source bringup_scripts/env.sh && python benchmarks/bench_sweep.py --plant benchmark \
        --json benchmarks/results_sweep_benchmark.json      # the HDD benchmark plant, ~3-5 min

The paper-plant sweep: step scenario, PD and RISE-NN, noise seeds 1..S x inertia error -0.5:0.8:5 x gain scale
0.8:1.2:3 (600 samples a run by default). The benchmark-plant sweep (``--plant benchmark``): every variation of
parameter set 1 (30) x seeds 1..10 x 1000 revolutions (220,000 samples a run, 66M in all) with the benchmark's
baseline controller (``--controllers`` for others), PES-scored, default batches (one seed's 30 variations a task);
the default workers are 2 then 1 (the embedded cluster's default, one per core, first). Every worker count runs the same tasks (same batch size, default: a quarter of
the runs of each controller, so 8 tasks), after a warm-up of every worker (kernels loaded), best of ``repeat``
sweeps on one cluster. samples/s = runs x samples / wall seconds from the first task submitted to the last result;
``cpu/s`` is the same over the workers' CPU seconds (steadier on a shared machine); ``speed-up`` is the wall
rate over the 1-worker rate of this run. Each sweep's table is checked to equal the first's, bit for bit. Not a
test: speed is reported, not asserted.

In the same run, the C reference (benchmarks/c_reference: the engine's loop as plain C, compiled here with the
system's cc) steps the sweep's runs (the paper plant: every run of every controller; the benchmark plant with its
baseline: one task's batch, seed 1's variations) on as many threads as the sweep has workers, warm, best of 3,
and "/ C" is the sweep's wall rate over that rate: what the sweep keeps of the machine's speed once its
disturbances, scoring, tasks and transfers are counted. Without a compiler the column says why it is empty.
"""
from __future__ import annotations

import argparse
import json
import math
import os
import resource
import sys
import time

import c_reference

from hdd_controller_pkg import kernels as ck
from hdd_plant_pkg.benchmark.parameter_sets import TRACK_PITCH
from hdd_tools.engine.benchmark_runs import baseline_model, pack_benchmark_runs
from hdd_tools.engine.packing import pack_runs
from hdd_tools.experiments.sweep.plan import BENCHMARK_SCENARIO, VARIATION_GROUPS, SweepPlan, parse_axis
from hdd_tools.experiments.sweep.results import same_results
from hdd_tools.experiments.sweep.runner import dask_client, groups_of, run_sweep
from hdd_tools.experiments.sweep.tasks import run_configs


def _cpu_seconds() -> float:
    usage = resource.getrusage(resource.RUSAGE_SELF)
    return usage.ru_utime + usage.ru_stime


def _best_of(call, repeat: int = 3) -> float:
    call()
    best = float("inf")
    for _ in range(repeat):
        t0 = time.perf_counter()
        call()
        best = min(best, time.perf_counter() - t0)
    return best


def c_reference_rate(plan: SweepPlan, threads: int) -> tuple[float | None, str]:
    """(samples/s of the C reference on the sweep's runs with ``threads`` threads, what it ran) or (None, why)."""
    if c_reference.load() is None:
        return None, c_reference.why_not()
    if plan.scenario == BENCHMARK_SCENARIO:
        group = groups_of(plan.runs())[0]
        specs = [s for s in group if s.seed == group[0].seed]
        if any(s.controller != "benchmark_baseline" for s in specs):
            return None, "the C reference steps the benchmark baseline only"
        packed = pack_benchmark_runs([c.physics() for c in run_configs(plan.scenario, specs)], None)
        cp = packed.controller_parameters
        seconds = _best_of(lambda: c_reference.benchmark(
            packed.batch, baseline_model(), cp[0, ck.C_TE], cp[0, ck.C_REF_STEP_TIME], cp[0, ck.C_REF_TARGET],
            TRACK_PITCH, threads))
        return len(specs) * packed.num_samples / seconds, f"benchmark loop, {len(specs)} runs (one task)"
    samples, seconds = 0, 0.0
    for group in groups_of(plan.runs()):
        packed = pack_runs([c.physics() for c in run_configs(plan.scenario, group)])
        seconds += _best_of(lambda: c_reference.lugre(packed, group[0].controller, threads))  # noqa: B023
        samples += packed.num_runs * packed.num_samples
    return samples / seconds, "LuGre loop, every run"


def measure(plan: SweepPlan, workers: int, batch_size: int | None, repeat: int, reference) -> dict:
    best: dict = {}
    with dask_client(None, workers) as client:
        for _ in range(repeat):
            cpu0 = sum(client.run(_cpu_seconds).values())
            load0 = os.getloadavg()[0]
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
                        "cpu_s": cpu, "samples_per_cpu_s": result.samples / cpu if cpu > 0 else math.nan,
                        "load_before": load0, "load_after": os.getloadavg()[0]}
    return best


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--plant", choices=("paper", "benchmark"), default="paper",
                   help="the paper's LuGre plant (step scenario) or the HDD benchmark plant")
    p.add_argument("--seeds", type=int, help="seeds 1..S (default: 20 paper, 10 benchmark)")
    p.add_argument("--samples", type=int, help="samples a run (default: 600 paper, 1000 revolutions benchmark)")
    p.add_argument("--controllers", help="benchmark plant: comma-separated (default: benchmark_baseline)")
    p.add_argument("--workers", type=int, nargs="+", help="worker counts (default: 1 2 paper, 2 1 benchmark)")
    p.add_argument("--repeat", type=int, help="sweeps per worker count, best kept (default: 3 paper, 1 benchmark)")
    p.add_argument("--batch-size", type=int, help="runs per task (default: a quarter of each controller's runs; "
                   "benchmark: one seed's variations)")
    p.add_argument("--json", help="also write the rows as JSON here")
    args = p.parse_args(argv)
    benchmark = args.plant == "benchmark"
    seeds = args.seeds or (10 if benchmark else 20)
    samples = args.samples or (1000 * 220 if benchmark else 600)
    workers = args.workers or ([2, 1] if benchmark else [1, 2])
    repeat = args.repeat or (1 if benchmark else 3)
    if benchmark:
        plan = SweepPlan(scenario=BENCHMARK_SCENARIO, controllers=tuple((args.controllers or
                                                                         "benchmark_baseline").split(",")),
                         seeds=tuple(range(1, seeds + 1)), plant_variations=VARIATION_GROUPS["nss_v1"],
                         overrides=(f"num_samples:={samples}",))
    else:
        plan = SweepPlan(seeds=tuple(range(1, seeds + 1)),
                         axes=(parse_axis("inertia_error", "-0.5:0.8:5"), parse_axis("gain_scale", "0.8:1.2:3")),
                         overrides=(f"num_samples:={samples}",))
    args.seeds, args.samples, args.workers, args.repeat = seeds, samples, workers, repeat
    runs = len(plan.runs())
    batch = args.batch_size or (None if benchmark else math.ceil(runs / len(plan.controllers) / 4))
    print(f"sweep: {plan.scenario}, {runs} runs x {samples} samples = {runs * samples:,} samples, batch "
          f"{batch or 'default'}, best of {repeat}; load average {os.getloadavg()[0]:.2f} before", file=sys.stderr)
    reference = [None]
    rows = [measure(plan, w, batch, repeat, reference) for w in workers]
    for r in rows:
        r["c_samples_per_s"], r["c_reference"] = c_reference_rate(plan, r["workers"])
        r["ratio_to_c"] = r["samples_per_s"] / r["c_samples_per_s"] if r["c_samples_per_s"] else None
    base = next((r["samples_per_s"] for r in rows if r["workers"] == 1), rows[0]["samples_per_s"])
    lines = ["| workers | runs | samples | tasks | wall [s] | samples/s | speed-up | worker CPU [s] | samples/cpu-s | "
             "C reference samples/s | / C | load average before / after |",
             "|---|---|---|---|---|---|---|---|---|---|---|---|"]
    for r in rows:
        r["speed_up"] = r["samples_per_s"] / base
        lines.append(f"| {r['workers']} | {r['runs']} | {r['samples']:,} | {r['tasks']} | {r['wall_s']:.2f} | "
                     f"{r['samples_per_s']:,.0f} | {r['speed_up']:.2f} | {r['cpu_s']:.2f} | "
                     f"{r['samples_per_cpu_s']:,.0f} | "
                     + (f"{r['c_samples_per_s']:,.0f} | {r['ratio_to_c']:.2f} | " if r["c_samples_per_s"] else "- | - | ")
                     + f"{r['load_before']:.1f} / {r['load_after']:.1f} |")
    print("\n".join(lines))
    print(f"C reference: {rows[0]['c_reference']}", file=sys.stderr)
    print(f"load average {os.getloadavg()[0]:.2f} after; every sweep's table equal to the first's", file=sys.stderr)
    if args.json:
        with open(args.json, "w", encoding="utf-8") as fh:
            json.dump({"command": "python benchmarks/bench_sweep.py " + " ".join(sys.argv[1:]),
                       "c_reference_flags": " ".join(c_reference.FLAGS), "args": vars(args), "rows": rows, "time": time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime()),
                       "table": "\n".join(lines)}, fh, indent=1)
    return 0


if __name__ == "__main__":
    sys.exit(main())
