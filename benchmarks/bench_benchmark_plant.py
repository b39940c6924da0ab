#!/usr/bin/env python3
"""The composed node graph on the HDD benchmark plant (every disturbance on, recording) against its 26,400
samples/s sector rate, and the same graph on the paper's LuGre plant in the same run for the ratio. Not a test.

    source bringup_scripts/env.sh && python benchmarks/bench_benchmark_plant.py [--samples 22000] [--json PATH]

Rows: composed_benchmark_pd_rec (plant_model hdd_benchmark, scenario "benchmark", PD) and composed_lugre_pd_rec
(scenario "step", PD), each samples/s as the plant reports it and its ratio to 26,400 samples/s (the benchmark's
7200 rpm x 220 sectors). The machine has 2 cores shared with other work: compare ratios within one run, and repeat.
"""
from __future__ import annotations

import argparse
import json
import os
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
    print(f"{'row':28s} {'samples/s':>10s} {'/ 26,400':>9s}")
    for name, row in rows.items():
        print(f"{name:28s} {row['samples_per_s']:10.0f} {row['ratio_to_sector_rate']:9.2f}")
    out = {"rows": rows, "load_before": load0, "load_after": os.getloadavg(), "cpus": os.cpu_count()}
    if args.json:
        Path(args.json).write_text(json.dumps(out, indent=1))
    return 0


if __name__ == "__main__":
    sys.exit(main())
