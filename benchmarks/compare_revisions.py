#!/usr/bin/env python3
"""Speed of this checkout against an older revision, side by side: HEAD / REV ratios measured in one run.

    source bringup_scripts/env.sh && nice -n 10 python benchmarks/compare_revisions.py --base REV [--head HEAD] \\
        [--bench bench_batch.py bench_simulator.py] [--rounds 5] [--json benchmarks/results_compare.json]

REV and HEAD (a commit: what is committed, not the working tree's edits) are each checked out into a temporary
git worktree (removed at the end, also on an error, SIGTERM or Ctrl-C). A worktree's packages are put first on
PYTHONPATH, so it runs with this checkout's venv and ROS workspace (messages and the `ros2` command); the Python
sources and the benchmark script are the revision's own. The benchmarks run at REV and at HEAD in turns, round
after round, so both see the same load; each round gives the ratio HEAD / REV of every figure (rates: above 1
means HEAD is faster) and the JSON keeps every round and the median.
"""
from __future__ import annotations

import argparse
import json
import os
import re
import shutil
import signal
import statistics
import subprocess
import sys
import tempfile
import time
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
PACKAGES = ("hdd_common", "hdd_plant_pkg", "hdd_controller_pkg", "hdd_tools")


@dataclass(frozen=True)
class Bench:
    """How to run one benchmark quickly and read its rates (higher is better) from what it writes: the revision's
    own benchmarks/<name> with ``args``, or, with ``code``, that Python source through the revision's public API."""

    args: tuple[str, ...]
    read: Callable[[Path, str], dict[str, float]]  # (its --json file, its stdout) -> {figure: rate}
    code: str | None = None


def _read_batch(json_path: Path, _stdout: str) -> dict[str, float]:
    """Per configuration: samples/s (wall), samples per CPU second, and the engine's rate over the C reference's
    (timed in turns in the same process: the figure the machine's load moves least)."""
    out = {}
    for r in json.loads(json_path.read_text(encoding="utf-8"))["rows"]:
        key = f"{r['controller']}_workers{r['workers']}"
        out[f"{key}_samples_per_s"] = float(r["samples_per_s"])
        out[f"{key}_samples_per_cpu_s"] = 1e9 / float(r["cpu_ns_per_sample"])
        if r.get("ratio_to_c"):
            out[f"{key}_engine_over_c"] = float(r["ratio_to_c"])
    return out


_SIMULATOR_LINE = re.compile(r"^(\w+)\s+in-process\s+([0-9.]+) samples/s", re.MULTILINE)


def _read_simulator(_json_path: Path, stdout: str) -> dict[str, float]:
    found = {f"{ctl}_simulator_samples_per_s": float(rate) for ctl, rate in _SIMULATOR_LINE.findall(stdout)}
    if not found:
        raise ValueError(f"no 'in-process ... samples/s' line in its output:\n{stdout}")
    return found


# The in-process simulator, best of 7 calls of a 100,000-sample run in one process (bench_simulator.py times one).
SIMULATE_BEST_OF = """
import time
from hdd_tools.engine.run_config import build_run_config
from hdd_tools.engine.simulator import simulate
for controller in ("pd", "rise_nn"):
    simulate(*build_run_config("step", controller, overrides=["num_samples:=10"]).physics())
    physics = build_run_config("step", controller, overrides=["num_samples:=100000"]).physics()
    best = float("inf")
    for _ in range(7):
        t0 = time.perf_counter()
        simulate(*physics)
        best = min(best, time.perf_counter() - t0)
    print(f"{controller} in-process {100000 / best:.0f} samples/s")
"""

BENCHES: dict[str, Bench] = {
    "bench_batch.py": Bench(("--repeat", "3", "--json", "{json}"), _read_batch),
    "bench_simulator.py": Bench(("--no-graph", "--samples", "100000"), _read_simulator),
    "simulate_best_of_7": Bench((), _read_simulator, SIMULATE_BEST_OF),
}


def ratios(head: dict[str, float], base: dict[str, float]) -> dict[str, float]:
    """HEAD / REV for every figure both revisions report."""
    return {key: head[key] / base[key] for key in sorted(head.keys() & base.keys()) if base[key] > 0}


def summarise(rounds: list[dict[str, float]]) -> dict[str, dict[str, float]]:
    """Per figure: the median of the per-round ratios, their minimum and maximum."""
    keys = sorted(set().union(*rounds)) if rounds else []
    out = {}
    for key in keys:
        values = [r[key] for r in rounds if key in r]
        out[key] = {"median": statistics.median(values), "min": min(values), "max": max(values)}
    return out


def run_bench(checkout: Path, name: str, bench: Bench) -> dict[str, float]:
    """Run ``benchmarks/<name>`` of ``checkout`` with its packages first on PYTHONPATH; its rates."""
    env = dict(os.environ)
    env["PYTHONPATH"] = os.pathsep.join([str(checkout / p) for p in PACKAGES] + [env.get("PYTHONPATH", "")])
    with tempfile.TemporaryDirectory(prefix="hdd-compare-") as tmp:
        json_path = Path(tmp) / "out.json"
        args = [a.replace("{json}", str(json_path)) for a in bench.args]
        cmd = ["-c", bench.code] if bench.code else [str(checkout / "benchmarks" / name), *args]
        proc = subprocess.run([sys.executable, *cmd], cwd=checkout, env=env, capture_output=True, text=True,
                              check=False)
        if proc.returncode != 0:
            raise RuntimeError(f"{name} at {checkout} exited {proc.returncode}:\n{proc.stdout}\n{proc.stderr}")
        return bench.read(json_path, proc.stdout)


def _git(*args: str) -> str:
    return subprocess.run(["git", "-C", str(REPO), *args], capture_output=True, text=True,
                          check=True).stdout.strip()


def compare(base: str, names: list[str], rounds: int, head: str = "HEAD",
            log: Callable[[str], None] = print) -> dict:
    """Every round runs each benchmark at REV and at HEAD (which goes first alternates); the ratios HEAD / REV."""
    base_commit = _git("rev-parse", "--verify", f"{base}^{{commit}}")
    head_commit = _git("rev-parse", "--verify", f"{head}^{{commit}}")
    tmp = Path(tempfile.mkdtemp(prefix="hdd-compare-"))
    worktree, head_tree = tmp / "base", tmp / "head"
    try:
        _git("worktree", "add", "--detach", str(worktree), base_commit)
        _git("worktree", "add", "--detach", str(head_tree), head_commit)
        result: dict = {"base": base_commit, "head": head_commit, "rounds": rounds,
                        "load_average_start": os.getloadavg()[0], "benchmarks": {}}
        for name in names:
            per_round: list[dict[str, float]] = []
            for k in range(rounds):
                order = [(head_tree, "head"), (worktree, "base")]
                if k % 2:
                    order.reverse()
                figures = {side: run_bench(checkout, name, BENCHES[name]) for checkout, side in order}
                per_round.append(ratios(figures["head"], figures["base"]))
                log(f"{name} round {k + 1}: " + ", ".join(f"{key} {v:.3f}" for key, v in per_round[-1].items()))
            result["benchmarks"][name] = {"per_round": per_round, "summary": summarise(per_round)}
        result["load_average_end"] = os.getloadavg()[0]
        return result
    finally:
        for tree in (worktree, head_tree):
            subprocess.run(["git", "-C", str(REPO), "worktree", "remove", "--force", str(tree)], check=False,
                           capture_output=True)
        shutil.rmtree(tmp, ignore_errors=True)
        subprocess.run(["git", "-C", str(REPO), "worktree", "prune"], check=False, capture_output=True)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--base", required=True, help="the revision to compare with (a commit, tag or branch)")
    parser.add_argument("--head", default="HEAD", help="the revision measured against it (%(default)s)")
    parser.add_argument("--bench", nargs="+", default=["bench_batch.py"], choices=sorted(BENCHES),
                        help="benchmarks to run (default: %(default)s)")
    parser.add_argument("--rounds", type=int, default=5, help="rounds, each HEAD and REV once (%(default)s)")
    parser.add_argument("--json", type=Path, default=REPO / "benchmarks" / "results_compare.json",
                        help="where to write the ratios (%(default)s)")
    args = parser.parse_args(argv)
    if args.rounds < 1:
        parser.error("--rounds must be at least 1")
    # A SIGTERM or Ctrl-C (also when started in the background, where SIGINT is ignored) still removes the worktree.
    signal.signal(signal.SIGTERM, lambda *_: sys.exit(143))
    signal.signal(signal.SIGINT, signal.default_int_handler)
    try:
        result = compare(args.base, args.bench, args.rounds, args.head)
    except subprocess.CalledProcessError as exc:
        print(f"compare_revisions: error: {' '.join(exc.cmd)}: {exc.stderr.strip()}", file=sys.stderr)
        return 1
    except RuntimeError as exc:
        print(f"compare_revisions: error: {exc}", file=sys.stderr)
        return 1
    result["command"] = "python benchmarks/compare_revisions.py " + " ".join(argv if argv is not None else sys.argv[1:])
    result["time"] = time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime())
    for name, bench in result["benchmarks"].items():
        print(f"{name}: median HEAD / REV over {args.rounds} rounds")
        for key, s in bench["summary"].items():
            print(f"  {key}: {s['median']:.3f} (rounds {s['min']:.3f}-{s['max']:.3f})")
    args.json.write_text(json.dumps(result, indent=1) + "\n", encoding="utf-8")
    print(f"wrote {args.json}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
