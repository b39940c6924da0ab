#!/usr/bin/env python3
"""The tuner on the batch engine against a previous revision's tuner, same search, same budget, in one run.

    source bringup_scripts/env.sh && python benchmarks/bench_tuner.py --baseline REV

Both run `python -m hdd_tools.experiments.tuner` (the baseline from `git archive <rev>` in a temporary folder, with
its own sources first on sys.path), one after the other, on one core each (--workers 1). Reported: wall and CPU
time (the child's user + sys, steadier on a shared machine), their ratios, and the final cost J of each, which must
be equal or lower for ours.

    python benchmarks/bench_tuner.py --generation

times one generation instead (evaluate_population of --popsize candidates around Table 1 on every default scenario,
full length) on the records path, recording the series the cost reads (tuner.COST_FIELDS) and, in turns in the same
process, every field; it prints the ratio and the records' bytes of each. benchmarks/bench_online_scores.py times
the online path (no trajectory) against it.
"""
from __future__ import annotations

import argparse
import os
import re
import resource
import subprocess
import sys
import tarfile
import tempfile
import time
from pathlib import Path

REPO = Path(__file__).resolve().parent.parent
PACKAGES = ("hdd_common", "hdd_plant_pkg", "hdd_controller_pkg", "hdd_tools")


def run_tuner(tree: Path, tuner_args: list[str]) -> dict:
    env = {**os.environ, "PYTHONPATH": os.pathsep.join(str(tree / p) for p in PACKAGES),
           "AMENT_PREFIX_PATH": os.environ.get("AMENT_PREFIX_PATH", "")}
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    t0 = time.perf_counter()
    out = subprocess.run([sys.executable, "-m", "hdd_tools.experiments.tuner", *tuner_args], env=env, cwd=tree,
                         capture_output=True, text=True, check=True).stdout
    wall = time.perf_counter() - t0
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    cpu = (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime)
    match = re.search(r"evaluations: J \S+ \(Table 1\) -> (\S+)", out)
    return {"wall_s": wall, "cpu_s": cpu, "cost": float(match.group(1)) if match else float("nan")}


def generation(popsize: int, repeat: int) -> int:
    import numpy as np

    from hdd_tools.engine import records
    from hdd_tools.experiments import tuner

    rng = np.random.default_rng(1)
    x0 = tuner.to_x("rise_nn", tuner.TABLE1["rise_nn"])
    population = [tuner.to_gains("rise_nn", x0 + rng.normal(0.0, 0.05, x0.size)) for _ in range(popsize)]
    allocated: list[int] = []
    real_allocate = records.Records.allocate

    def counting(*args, **kwargs):  # the bytes of every record the generation allocates
        r = real_allocate(*args, **kwargs)
        allocated.append(r.meas.nbytes + r.ctrl.nbytes + r.selected.nbytes + r.weights.nbytes)
        return r

    records.Records.allocate = counting  # type: ignore[method-assign]
    best = {"selected": float("inf"), "every": float("inf")}
    nbytes = {}
    fields = tuner.COST_FIELDS
    for _ in range(repeat + 1):  # the first turn compiles and fills the pools
        for name, chosen in (("selected", fields), ("every", None)):
            tuner.COST_FIELDS = chosen  # type: ignore[assignment]
            allocated.clear()
            t0 = time.perf_counter()
            tuner.evaluate_population("rise_nn", population, full_length=True, online=False)
            best[name] = min(best[name], time.perf_counter() - t0)
            nbytes[name] = sum(allocated)
    print(f"one generation: {popsize} RISE-NN candidates x {len(tuner.DEFAULT_SCENARIOS)} scenarios, full length, "
          f"best of {repeat}, load average {os.getloadavg()[0]:.2f}\n")
    print("| records | wall [s] | records' bytes |\n|---|---|---|")
    print(f"| {', '.join(fields)} | {best['selected']:.3f} | {nbytes['selected'] / 1e6:.1f} MB |")
    print(f"| every field | {best['every']:.3f} | {nbytes['every'] / 1e6:.1f} MB |")
    print(f"\nspeed-up {best['every'] / best['selected']:.2f}x, records {nbytes['every'] / nbytes['selected']:.1f}x "
          "smaller")
    return 0


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--generation", action="store_true", help="time one generation, its fields against all")
    parser.add_argument("--popsize", type=int, default=60, help="candidates of --generation (%(default)s)")
    parser.add_argument("--repeat", type=int, default=3, help="turns of --generation (%(default)s)")
    parser.add_argument("--baseline", default="600b2ec", help="git revision of the previous tuner (%(default)s)")
    parser.add_argument("--tuner-args", default="--controller rise_nn --method de --maxiter 3 --popsize 6 --seed 1",
                        help="the search both run (%(default)s)")
    args = parser.parse_args()
    if args.generation:
        return generation(args.popsize, args.repeat)
    tuner_args = [*args.tuner_args.split(), "--workers", "1"]
    with tempfile.TemporaryDirectory() as tmp:
        archive = Path(tmp) / "baseline.tar"
        subprocess.run(["git", "-C", str(REPO), "archive", "-o", str(archive), args.baseline], check=True)
        with tarfile.open(archive) as tar:
            tar.extractall(Path(tmp) / "tree", filter="data")
        print(f"load average at start: {os.getloadavg()[0]:.2f}", flush=True)
        base = run_tuner(Path(tmp) / "tree", tuner_args)
        ours = run_tuner(REPO, tuner_args)
        print(f"load average at end: {os.getloadavg()[0]:.2f}")
    print(f"tuner {' '.join(tuner_args)}\n")
    print("| tuner | wall [s] | CPU [s] | final J |\n|---|---|---|---|")
    print(f"| {args.baseline} (sequential simulator) | {base['wall_s']:.1f} | {base['cpu_s']:.1f} | {base['cost']:.6g} |")
    print(f"| this tree (batch engine) | {ours['wall_s']:.1f} | {ours['cpu_s']:.1f} | {ours['cost']:.6g} |")
    print(f"\nspeed-up: {base['wall_s'] / ours['wall_s']:.1f}x wall, {base['cpu_s'] / ours['cpu_s']:.1f}x CPU")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
