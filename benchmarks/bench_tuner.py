#!/usr/bin/env python3
"""The tuner on the batch engine against a previous revision's tuner, same search, same budget, in one run.

    source bringup_scripts/env.sh && python benchmarks/bench_tuner.py --baseline REV

Both run `python -m hdd_tools.experiments.tuner` (the baseline from `git archive <rev>` in a temporary folder, with
its own sources first on sys.path), one after the other, on one core each (--workers 1). Reported: wall and CPU
time (the child's user + sys, steadier on a shared machine), their ratios, and the final cost J of each, which must
be equal or lower for ours.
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


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--baseline", default="600b2ec", help="git revision of the previous tuner (%(default)s)")
    parser.add_argument("--tuner-args", default="--controller rise_nn --method de --maxiter 3 --popsize 6 --seed 1",
                        help="the search both run (%(default)s)")
    args = parser.parse_args()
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
