#!/usr/bin/env python3
"""The composed node graph on the HDD benchmark plant (every disturbance on, recording) against its 26,400
samples/s sector rate, and the same graph on the paper's LuGre plant in the same run for the ratio. Not a test.

    source bringup_scripts/env.sh && python benchmarks/bench_benchmark_plant.py [--samples 22000] [--json PATH]

Rows: composed_benchmark_pd_rec (plant_model hdd_benchmark, scenario "benchmark", PD) and composed_lugre_pd_rec
(scenario "step", PD), each samples/s as the plant reports it and its ratio to 26,400 samples/s (the benchmark's
7200 rpm x 220 sectors). The machine has 2 cores shared with other work: compare ratios within one run, and repeat.

Rows engine_loop_threads<k>: the engine's benchmark loop alone (hdd_tools.engine.benchmark_loop.run_benchmark_loop,
through run_benchmark_series: the 30 variations of parameter set 1, seed 1, the baseline controller, the
disturbances drawn and the runs packed beforehand, outside the timing) on k threads, warm, best of 3, and its ratio
to the C reference (benchmarks/c_reference) on the same runs and threads in the same run, by wall time and by the
process's CPU time ("/ C (CPU)": on a busy machine the steadier of the two).
"""
from __future__ import annotations

import argparse
import json
import os

# Packing the runs calls BLAS (scipy); OpenBLAS's threads then spin on the cores for a while and would be timed as
# the loop's CPU time (and take a core from its second thread): one BLAS thread, as the sweep's Dask workers have.
os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")
import sys
import tempfile
import time
from pathlib import Path

SECTOR_RATE = 26_400.0  # samples/s of the benchmark's PES (hdd_plant_pkg.benchmark.parameter_sets)


def composed(scenario: str, samples: int, tmp: Path) -> dict:
    from hdd_tools.engine.run_config import build_run_config
    from hdd_tools.rostools.composed import run_composed

    cfg = build_run_config(scenario, "pd", overrides=[f"num_samples:={samples}"])
    t0 = time.perf_counter()
    result = run_composed(cfg, tmp / scenario, record=True, timeout=900, quiet=True)
    return {"samples_per_s": result.samples_per_second, "wall_s_incl_startup": time.perf_counter() - t0,
            "samples": samples, "ratio_to_sector_rate": result.samples_per_second / SECTOR_RATE}


def engine_loop(samples: int, threads: int) -> dict:
    import numpy as np

    import c_reference
    from hdd_controller_pkg import kernels as ck
    from hdd_plant_pkg.benchmark.parameter_sets import TRACK_PITCH
    from hdd_tools.engine.benchmark_runs import (WINDOW, baseline_model, pack_benchmark_runs,
                                                 run_packed_benchmark_series)
    from hdd_tools.engine.run_config import build_run_config

    p, c = build_run_config("benchmark", "benchmark_baseline", overrides=[f"num_samples:={samples}"]).physics()
    runs = [({**p, "benchmark.variation": v}, c) for v in range(30)]

    def best(call, prepare=lambda: None) -> np.ndarray:
        """(wall, CPU) seconds of the process in call(prepare()), each the least of 3 calls after a warm one."""
        call(prepare())
        out = np.full(2, np.inf)
        for _ in range(3):
            arguments = prepare()
            t0, c0 = time.perf_counter(), time.process_time()
            call(arguments)
            out = np.minimum(out, (time.perf_counter() - t0, time.process_time() - c0))
        return out

    # The loop on runs packed beforehand (it steps them in place: a fresh pack each time, outside the timing).
    seconds = best(lambda packed: run_packed_benchmark_series(packed, threads, WINDOW),
                   lambda: pack_benchmark_runs(runs, None, threads))
    n = len(runs) * samples
    row = {"samples_per_s": n / seconds[0], "samples_per_cpu_s": n / seconds[1], "threads": threads,
           "runs": len(runs), "samples": samples}
    if c_reference.load() is None:
        row["c_reference"] = c_reference.why_not()
        return row
    packed = pack_benchmark_runs(runs, None)
    cp = packed.controller_parameters
    out = np.empty((2, len(runs), samples))
    c_seconds = best(lambda _: c_reference.benchmark(packed.batch, baseline_model(), cp[0, ck.C_TE],
                                                   cp[0, ck.C_REF_STEP_TIME], cp[0, ck.C_REF_TARGET], TRACK_PITCH,
                                                   threads, out))
    # The CPU ratio does not depend on how busy the machine is (the wall ratio does: the two are timed apart).
    row.update(c_samples_per_s=n / c_seconds[0], ratio_to_c=c_seconds[0] / seconds[0],
               c_samples_per_cpu_s=n / c_seconds[1], ratio_to_c_cpu=c_seconds[1] / seconds[1])
    return row


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--samples", type=int, default=22_000, help="samples per run (22,000 = 100 revolutions)")
    parser.add_argument("--json", default=None, help="write the results here")
    args = parser.parse_args()
    if args.samples < 1000:
        parser.error("--samples must be >= 1000 (the rate is measured over the run)")
    load0 = os.getloadavg()
    with tempfile.TemporaryDirectory() as tmp:
        rows = {"composed_benchmark_pd_rec": composed("benchmark", args.samples, Path(tmp)),
                "composed_lugre_pd_rec": composed("step", args.samples, Path(tmp))}
    for threads in (1, 2):
        rows[f"engine_loop_threads{threads}"] = engine_loop(args.samples, threads)
    print(f"{'row':28s} {'samples/s':>10s} {'/ 26,400':>9s} {'C samples/s':>12s} {'/ C':>5s} {'/ C (CPU)':>9s}")
    for name, row in rows.items():
        c_rate = (f"{row['c_samples_per_s']:12.0f} {row['ratio_to_c']:5.2f} {row['ratio_to_c_cpu']:9.2f}"
                  if "ratio_to_c" in row else "")
        print(f"{name:28s} {row['samples_per_s']:10.0f} {row['samples_per_s'] / SECTOR_RATE:9.2f} {c_rate}")
    out = {"command": "python benchmarks/bench_benchmark_plant.py " + " ".join(sys.argv[1:]), "rows": rows, "load_before": load0, "load_after": os.getloadavg(), "cpus": os.cpu_count()}
    if args.json:
        Path(args.json).write_text(json.dumps(out, indent=1))
    return 0


if __name__ == "__main__":
    sys.exit(main())
