#!/usr/bin/env python3
"""The main job's time (the study's runs and its report) and where it goes, run by run: two variants in alternating
order per round, every bag made anew, each variant in its own process on its own private ROS domain.

    source bringup_scripts/env.sh && python benchmarks/bench_main_job.py --runs 8 --spread --rounds 2
    python benchmarks/bench_main_job.py --tree /path/to/other/checkout --rounds 2   # this checkout against another

Without --tree the variants are this checkout's nodes started once (managed_graph) against fresh nodes per run;
with --tree, this checkout against the checkout at PATH (both with nodes started once; its own env.sh is sourced).
The ratio within one round is the figure: the absolute times follow the machine's load (printed, with the load
average). Per run (from the manager's clock and the plant's log stamps): set-up (pair start when one starts,
parameters, recorder, activation), wait (activation to sample 0: discovery, the recorder's matching,
fault.discovery_wait), loop (sample 0 to the last), drain (the plant's end of run), close (the recorder's bag
closed, deactivation, the bag check), gap (to the next run: scoring when serial), and the scoring time itself.
Writes benchmarks/results_main_job.json (--json).
"""
from __future__ import annotations

import argparse
import contextlib
import inspect
import json
import os
import shlex
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

HERE = Path(__file__).resolve()
REPO = HERE.parent.parent
STEPS = ("setup", "wait", "loop", "drain", "close", "gap")


def pick_runs(count: int | None, spread: bool, samples: int | None = None) -> list[Any]:
    """The study's runs (``samples``: its 50 us runs that long, the others as long in simulated time)."""
    from hdd_tools.experiments.study import study_configs

    runs = study_configs([f"num_samples:={samples}"] if samples else None)
    if not count or count >= len(runs):
        return runs
    if not spread:
        return runs[:count]
    return [runs[round(i * (len(runs) - 1) / max(count - 1, 1))] for i in range(count)]


# --- the worker: one variant, in this process, instrumented from outside (works on either checkout's code)
def _timed(record: list, fn: Any) -> Any:
    def wrapper(*args: Any, **kwargs: Any) -> Any:
        t0 = time.time()
        try:
            return fn(*args, **kwargs)
        finally:
            record.append((t0, time.time()))
    return wrapper


def _plant_segments(nodes: Path) -> list[dict[str, float]]:
    """Per run, the plant log's stamps: first 'waiting' after the previous run, 'starting', 'run complete', 'ended'."""
    keys = (("waiting for a controller", "waiting"), ("starting ", "starting"), ("run complete: ", "complete"),
            ("ended with exit code", "ended"))
    segments: list[dict[str, float]] = []
    logs = sorted((nodes / "logs").glob("plant.*.log"), key=lambda p: int(p.suffixes[0][1:]))
    for log in logs:
        current: dict[str, float] = {}
        for line in log.read_text(errors="replace").splitlines():
            try:
                stamp = float(line.split("] [", 2)[1].split("]")[0])
            except (IndexError, ValueError):
                continue
            for text, key in keys:
                if text in line and key not in current:
                    current[key] = stamp
            if "ended" in current:
                segments.append(current)
                current = {}
    return segments


def worker(args: argparse.Namespace) -> int:
    from hdd_tools.experiments import study
    from hdd_tools.rostools.ros_domain import ensure_own_domain

    ensure_own_domain("bench_main_job")
    runs = pick_runs(args.runs, args.spread, args.samples)
    out = Path(args.out)
    scored: list = []
    study.score_bag = _timed(scored, study.score_bag)  # type: ignore[attr-defined]
    calls: list = []
    phases: list[dict[str, float]] = []
    if args.once:
        from hdd_tools.rostools import managed_graph

        run = managed_graph.ManagedGraph.run

        def instrumented(self: Any, cfg: Any, run_dir: Path, **kwargs: Any) -> Any:
            t0 = time.time()
            result = run(self, cfg, run_dir, **kwargs)
            calls.append((t0, time.time(), Path(run_dir).name))
            phases.append(dict(getattr(result, "phases", {}) or {}))
            return result

        managed_graph.ManagedGraph.run = instrumented  # type: ignore[method-assign]
    load0 = os.getloadavg()[0]
    t0 = time.perf_counter()
    # As run_paper_study.py runs it (a checkout without figures drawn beside the runs draws them in the report).
    accepted = inspect.signature(study.run_study).parameters
    options: dict[str, Any] = {"figures": True} if "figures" in accepted else {}
    if args.lanes > 1:
        if "lanes" not in accepted:
            raise SystemExit(f"{REPO}: the study has no lanes")
        options["lanes"] = args.lanes
    scores = study.run_study(out, runs=runs, force=True, progress=lambda _m: None, nodes_once=args.once, **options)
    t1 = time.perf_counter()
    study.write_report(out, scores, "bench_main_job")
    t2 = time.perf_counter()
    per_run = []
    # The plant log's stamps only for one lane: lanes run side by side, each with logs of its own.
    segments = _plant_segments(out / "nodes") if args.once and args.lanes == 1 else []
    for i, (start, end, name) in enumerate(calls):
        seg = segments[i] if i < len(segments) else {}
        nxt = calls[i + 1][0] if i + 1 < len(calls) and args.lanes == 1 else None
        row = {"run": name, "total": end - start,
               "setup": seg.get("waiting", start) - start, "wait": seg.get("starting", 0) - seg.get("waiting", 0),
               "loop": seg.get("complete", 0) - seg.get("starting", 0),
               "drain": seg.get("ended", 0) - seg.get("complete", 0), "close": end - seg.get("ended", end),
               "gap": (nxt - end) if nxt is not None else 0.0, "phases": phases[i]}
        per_run.append(row)
    scoring = [b - a for a, b in scored]
    result = {"variant": args.variant, "tree": str(REPO), "runs": len(runs), "lanes": args.lanes,
              "samples": sum(r.cfg.num_samples for r in runs), "load_start": load0, "load_end": os.getloadavg()[0],
              "study_s": t1 - t0, "report_s": t2 - t1, "total_s": t2 - t0, "scoring_s": sum(scoring),
              "per_run": per_run}
    Path(args.json).write_text(json.dumps(result, indent=1))
    return 0


# --- the trust check with the nodes up
ROGUE_U = -2.5  # V: the rogue's command, one the loop never gives by itself


def trust_check(repeats: int, tmp: Path, max_runs: int = 40) -> dict:
    """A rogue commander joins the domain while the nodes are up (between two runs) and stays; the main job's runs
    go on back to back until one is refused. Per repeat: the time from the rogue's appearance (its publisher made: it
    prints "rogue up") to the plant's refusal (the stamp of its guard fault line), the runs that ended meanwhile,
    and the rogue commands the plant applied in any of them (from the bags: none expected)."""
    from hdd_tools.bag import read_series
    from hdd_tools.engine.run_config import build_run_config
    from hdd_tools.rostools.graph_runner import RunFailed
    from hdd_tools.rostools.managed_graph import ManagedGraph
    from hdd_tools.rostools.ros_domain import ensure_own_domain

    ensure_own_domain("bench_main_job")
    cfg = build_run_config("step", "pd", overrides=["num_samples:=400"])
    rogue_script = REPO / "tests" / "graph" / "test_rogue.py"  # run as a script, it is the rogue (see its end)
    rows = []
    with ManagedGraph(tmp / "trust" / "nodes", timeout=120) as graph:
        graph.run(cfg, tmp / "trust" / "first")
        for i in range(repeats):
            rogue = subprocess.Popen([sys.executable, str(rogue_script), "commander", repr(ROGUE_U)],
                                     stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True,
                                     start_new_session=True, env={**os.environ, "PYTHONUNBUFFERED": "1"})
            assert rogue.stdout is not None
            for line in rogue.stdout:
                if line.startswith("rogue up"):
                    break
            up = time.time()
            plant_log = graph.processes["plant"].log
            start = plant_log.stat().st_size
            clean, applied, refused = 0, 0, None
            try:
                while refused is None and clean < max_runs:
                    run_dir = tmp / "trust" / f"rogue{i}_{clean}"
                    try:
                        graph.run(cfg, run_dir)
                        clean += 1
                    except RunFailed as exc:
                        refused = exc.exit_codes.get("plant")
                    state = read_series(run_dir / "bag").get("/hdd/plant_state", {})
                    applied += int((state["u_applied"] == ROGUE_U).sum()) if "u_applied" in state else 0
            finally:
                rogue.terminate()
                rogue.wait(30)
            fault = next((line for line in plant_log.read_bytes()[start:].decode(errors="replace").splitlines()
                          if " fault " in line and ("several_publishers" in line or "second_publisher" in line)), "")
            stamp = float(fault.split("] [", 2)[1].split("]")[0]) if fault else float("nan")
            rows.append({"plant_exit_code": refused, "seconds_from_rogue_up_to_refusal": stamp - up,
                         "runs_ended_before": clean, "rogue_commands_applied": applied,
                         "fault": fault.split("]: ", 1)[-1][:90]})
            print(f"trust check {i + 1}: refused {stamp - up:.3f} s after the rogue appeared, {clean} runs ended "
                  f"before, {applied} rogue commands applied: {rows[-1]['fault']}", flush=True)
            graph.run(cfg, tmp / "trust" / f"after{i}")  # the rogue gone: the same nodes run again
    latencies = [r["seconds_from_rogue_up_to_refusal"] for r in rows]
    return {"repeats": rows, "run": "step pd, 400 samples at 50 us, back to back", "median_s":
            statistics.median(latencies), "max_s": max(latencies),
            "rogue_commands_applied": sum(r["rogue_commands_applied"] for r in rows)}


# --- the variants' outputs compared
def same_outputs(a: Path, b: Path) -> dict[str, Any]:
    """Whether two study outputs hold the same runs: every score but the bag's path (NaN equal to NaN), and every
    message of every loop topic and /clock byte for byte (not the log and publish times, wall-clock dependent)."""
    from hdd_common.topics import CLOCK, LOOP_TOPICS
    from hdd_tools.bag import open_bag

    def scores(out: Path) -> dict[str, dict]:
        return {s["run"]: {k: v for k, v in s.items() if k != "bag"}
                for s in json.loads((out / "scores.json").read_text())}

    sa, sb = scores(a), scores(b)
    differ = sorted(run for run in sa.keys() | sb.keys() if json.dumps(sa.get(run)) != json.dumps(sb.get(run)))
    bags = []
    for run in sorted(sa.keys() & sb.keys()):
        bag_a, bag_b = open_bag(a / "runs" / run / "bag"), open_bag(b / "runs" / run / "bag")
        if any(list(bag_a.raw(t).data) != list(bag_b.raw(t).data) for t in (*LOOP_TOPICS, CLOCK)):
            bags.append(run)
    return {"runs": len(sa), "scores_differ": differ, "bags_differ": bags,
            "identical": not differ and not bags and sa.keys() == sb.keys()}


# --- the driver
def run_variant(name: str, tree: Path, once: bool, args: argparse.Namespace, tmp: Path, round_: int,
                lanes: int = 1) -> dict:
    out, result = tmp / f"round{round_}_{name}", tmp / f"round{round_}_{name}.json"
    cmd = [sys.executable if tree == REPO else "python", str(HERE), "--worker", "--variant", name, "--out", str(out),
           "--json", str(result), *(["--once"] if once else []), *(["--spread"] if args.spread else []),
           *(["--lanes", str(lanes)] if lanes > 1 else []),
           *(["--runs", str(args.runs)] if args.runs else []),
           *(["--samples", str(args.samples)] if args.samples else [])]
    env = dict(os.environ)
    env.pop("ROS_DOMAIN_ID", None)  # each worker takes a private domain of its own
    if tree != REPO:
        script = f"cd {shlex.quote(str(tree))} && source bringup_scripts/env.sh >/dev/null && {shlex.join(cmd)}"
        cmd = ["bash", "-c", script]
        # The other checkout's own workspace, not ours; the ROS wheels' bootstrap sets the library path again.
        for var in ("AMENT_PREFIX_PATH", "PYTHONPATH", "COLCON_PREFIX_PATH", "CMAKE_PREFIX_PATH", "HDD_ENV_OK",
                    "LD_LIBRARY_PATH", "_ROS_WHEELS_BOOTSTRAP_COMPLETE"):
            env.pop(var, None)
    subprocess.run(cmd, env=env, check=True, cwd=tree)
    data = json.loads(result.read_text())
    print("  " + summary(data), flush=True)
    return data


def summary(result: dict) -> str:
    rows = result["per_run"]
    steps = " ".join(f"{s} {sum(r[s] for r in rows):.1f}" for s in STEPS) if rows else ""
    return (f"{result['variant']:>6}: {result['total_s']:7.1f} s (runs {result['study_s']:.1f}, report "
            f"{result['report_s']:.1f}; scoring {result['scoring_s']:.1f} s) | {steps} | load {result['load_start']:.1f}"
            f"->{result['load_end']:.1f}")


def show(report: dict) -> None:
    """The rounds, their ratios and per-run steps, and the trust check, from a results JSON."""
    for r, rnd in enumerate(report.get("rounds", []), 1):
        same = rnd.get("same_outputs", {})
        print(f"round {r} ({' then '.join(rnd['order'])}): ratio {' / '.join(report['variants'])} {rnd['ratio']:.3f}"
              + (f"; bags and scores {'identical' if same['identical'] else 'DIFFER'} ({same['runs']} runs)"
                 if same else ""))
        for name in report["variants"]:
            res = rnd["results"][name]
            print("  " + summary(res))
            phases: dict[str, float] = {}
            for row in res["per_run"]:
                for key, value in row["phases"].items():
                    phases[key] = phases.get(key, 0.0) + value
            if phases:
                print("    managed_graph steps [s]: " + ", ".join(f"{k} {v:.1f}" for k, v in phases.items()))
    if report.get("rounds"):
        print(f"median ratio {report['ratio_median']:.3f} ({report['command']})")
    trust = report.get("trust_check")
    if trust:
        for i, row in enumerate(trust["repeats"], 1):
            print(f"trust check {i}: refused {row['seconds_from_rogue_up_to_refusal']:.3f} s after the rogue appeared, "
                  f"{row.get('runs_ended_before', '?')} runs ended before, {row.get('rogue_commands_applied', '?')} rogue "
                  f"commands applied: {row['fault'][:60]}")
        print(f"trust check: median {trust['median_s']:.3f} s, max {trust.get('max_s', float('nan')):.3f} s, "
              f"{trust.get('rogue_commands_applied', '?')} rogue commands applied ({trust.get('run', '')}; "
              f"{report.get('trust_command', '')})")


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--runs", type=int, default=None, help="N study runs (default: all 32)")
    parser.add_argument("--spread", action="store_true", help="the N runs spread over the study (else its first N)")
    parser.add_argument("--samples", type=int, default=None, metavar="N",
                        help="the 50 us runs N samples long, the 5 us runs 10 N (default: the study's lengths)")
    parser.add_argument("--rounds", type=int, default=1)
    parser.add_argument("--tree", type=Path, help="compare with the checkout at this path (its env.sh is sourced)")
    parser.add_argument("--trust", type=int, default=0, metavar="N",
                        help="also time the trust check N times: a rogue commander appearing while the nodes are up")
    parser.add_argument("--lanes", type=int, default=1, metavar="N",
                        help="this checkout's study in N lanes (managed_lanes); without --tree, against 1 lane")
    parser.add_argument("--keep", type=Path, metavar="DIR",
                        help="keep every round's study output in DIR (to compare the variants' bags and scores)")
    parser.add_argument("--json", default=str(REPO / "benchmarks" / "results_main_job.json"))
    parser.add_argument("--show", action="store_true", help="print what the --json file holds, run nothing")
    parser.add_argument("--worker", action="store_true", help=argparse.SUPPRESS)
    parser.add_argument("--once", action="store_true", help=argparse.SUPPRESS)
    parser.add_argument("--variant", help=argparse.SUPPRESS)
    parser.add_argument("--out", help=argparse.SUPPRESS)
    args = parser.parse_args()
    if args.worker:
        return worker(args)
    if args.show:
        show(json.loads(Path(args.json).read_text()))
        return 0
    variants = ([("new", REPO, True), ("old", args.tree.resolve(), True)] if args.tree else
                [("lanes", REPO, True), ("one_lane", REPO, True)] if args.lanes > 1 else
                [("once", REPO, True), ("fresh", REPO, False)])
    runs = pick_runs(args.runs, args.spread, args.samples)
    print(f"{len(runs)} runs, {sum(r.cfg.num_samples for r in runs)} samples, variants "
          + ", ".join(f"{n} ({t})" for n, t, _o in variants) + f"; load average {os.getloadavg()[0]:.2f}")
    rounds: list[dict] = []

    def write(rounds: list[dict], trust: dict | None) -> None:
        write_json(args.json, variants, rounds, trust)

    if args.keep:
        args.keep.mkdir(parents=True, exist_ok=True)
    with (contextlib.nullcontext(str(args.keep.resolve())) if args.keep else
          tempfile.TemporaryDirectory(prefix="bench_main_job_")) as tmp:
        if args.trust:
            write(rounds, trust_check(args.trust, Path(tmp)))
        for r in range(args.rounds):
            order = variants if r % 2 == 0 else variants[::-1]
            results = {name: run_variant(name, tree, once, args, Path(tmp), r,
                                         args.lanes if name in ("new", "lanes") else 1)
                       for name, tree, once in order}
            a, b = (results[v[0]] for v in variants)
            ratio = a["total_s"] / b["total_s"]
            loops = [sum(x["loop"] for x in res["per_run"]) for res in (a, b)]
            print(f"  round {r + 1} ({' then '.join(n for n, _t, _o in order)}): ratio "
                  f"{variants[0][0]}/{variants[1][0]} {ratio:.3f}"
                  + (f"; outside the loops {(a['total_s'] - loops[0]) / (b['total_s'] - loops[1]):.3f}"
                     if all(loops) else ""))
            same = same_outputs(*(Path(tmp) / f"round{r}_{v[0]}" for v in variants))
            print(f"  outputs {'identical' if same['identical'] else 'DIFFER'}: {same}", flush=True)
            rounds.append({"order": [n for n, _t, _o in order], "results": results, "ratio": ratio,
                           "same_outputs": same})
            write(rounds, None)
    if rounds:
        print(f"median ratio {variants[0][0]}/{variants[1][0]} "
              f"{statistics.median(r['ratio'] for r in rounds):.3f}")
    print(f"written {args.json}")
    return 0


def write_json(path: str, variants: list, rounds: list, trust: dict | None) -> None:
    """What was measured now; what this command did not measure (rounds or the trust check) stays as it was."""
    try:
        report = json.loads(Path(path).read_text())
    except (OSError, ValueError):
        report = {}
    command = "python " + " ".join(sys.argv)
    if rounds:
        ratios = [r["ratio"] for r in rounds]
        report.update(command=command, variants=[n for n, _t, _o in variants], rounds=rounds,
                      ratio_median=statistics.median(ratios))
    if trust is not None:
        report.update(trust_command=command, trust_check=trust)
    Path(path).write_text(json.dumps(report, indent=1))


if __name__ == "__main__":
    raise SystemExit(main())
