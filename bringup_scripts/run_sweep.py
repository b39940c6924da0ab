#!/usr/bin/env python3
"""Monte-Carlo sweep of the loop on Dask distributed: results to Parquet, a Markdown report with figures.

    source bringup_scripts/env.sh
    python bringup_scripts/run_sweep.py --seeds 10 --inertia-error -0.5:0.8:5 --gain-scale 0.8:1.2:3
    python bringup_scripts/run_sweep.py --seeds 4 --random 200 --inertia-error -0.5:0.8 --lugre fs=1.2:1.8 \
        --gain-scale 0.8:1.2 --out output/sweep_random
    python bringup_scripts/run_sweep.py ... --scheduler tcp://host:8786     # or DASK_SCHEDULER_ADDRESS=...
    python bringup_scripts/run_sweep.py --rerun output/sweep/results.parquet --row 17 [--composed]
    python bringup_scripts/run_sweep.py --scenario benchmark --plant-variations nss --seeds 10 --revolutions 1000 \
        --out output/benchmark_sweep      # the HDD benchmark plant: baseline, PD, RISE-NN, PES scores

Without --scheduler (and DASK_SCHEDULER_ADDRESS) an embedded LocalCluster runs one worker per core, one thread
each. Exit status: 0 done, 1 bad input (one line on stderr), 2 the sweep failed, 3 a re-run differs from its row,
130 interrupted (Ctrl-C or SIGTERM: the embedded cluster is closed, nothing is written).
See docs/sweeps.md.
"""
from __future__ import annotations

import argparse
import shlex
import signal
import sys
import time
from pathlib import Path

from hdd_plant_pkg.benchmark import SECTORS_PER_REVOLUTION
from hdd_tools.engine.run_config import SCENARIOS, ConfigError, project_version
from hdd_tools.experiments.sweep.plan import (BENCHMARK_SCENARIO, GAIN_SCALE, INERTIA_ERROR, LUGRE_PARAMETERS,
                                             SweepPlan, controller_types, expand_variations, parse_axis,
                                             parse_seeds)
from hdd_tools.experiments.sweep.results import ResultsError

EXIT_BAD_INPUT, EXIT_FAILED, EXIT_DIFFERS, EXIT_INTERRUPTED = 1, 2, 3, 130


SPEC_OPTIONS = ("--inertia-error", "--gain-scale", "--lugre")


DEFAULT_OUT = Path("output/sweep")


def joined_negative_specs(argv: list[str]) -> list[str]:
    """`--inertia-error -0.5:0.8:5` as `--inertia-error=-0.5:0.8:5`: argparse takes a value starting with '-' that
    is not a plain number for an option."""
    out: list[str] = []
    i = 0
    while i < len(argv):
        value = argv[i + 1] if i + 1 < len(argv) else ""
        if argv[i] in SPEC_OPTIONS and len(value) > 1 and value[0] == "-" and (value[1].isdigit() or value[1] == "."):
            out.append(f"{argv[i]}={argv[i + 1]}")
            i += 2
        else:
            out.append(argv[i])
            i += 1
    return out


class _Parser(argparse.ArgumentParser):
    def error(self, message: str) -> None:  # type: ignore[override]
        # One line and the bad-input status (argparse's own is 2, this script's "the sweep failed").
        print(f"run_sweep: error: {message} (see --help)", file=sys.stderr)
        sys.exit(EXIT_BAD_INPUT)


def parse_args(argv: list[str]) -> argparse.Namespace:
    p = _Parser(prog="run_sweep.py", description=__doc__.splitlines()[0])
    p.add_argument("--scenario", default="step", choices=(*SCENARIOS, BENCHMARK_SCENARIO),
                   help="scenario file (default: %(default)s); benchmark: the HDD benchmark plant, PES scores")
    p.add_argument("--controllers", help="comma-separated (default: pd,rise_nn; benchmark: "
                   + ",".join(controller_types(BENCHMARK_SCENARIO)) + ")")
    p.add_argument("--plant-variations",
                   help="comma-separated: paper (the default), or for --scenario benchmark nss_v1 (30), nss_v2 "
                        "(54), nss (both, the default) or single ones nss_v1_00..nss_v2_53")
    p.add_argument("--revolutions", type=int, help="benchmark runs: revolutions of 220 samples (num_samples)")
    p.add_argument("--seeds", default="1", help="N (noise seeds 1..N), a:b or a,b,c (default: %(default)s)")
    p.add_argument("--inertia-error", metavar="SPEC", help="start:stop:count, start:stop, a,b,c or a value")
    p.add_argument("--lugre", metavar="NAME=SPEC", action="append", default=[],
                   help=f"a LuGre parameter axis, NAME in {', '.join(LUGRE_PARAMETERS)} (repeatable)")
    p.add_argument("--gain-scale", metavar="SPEC", help="relative factor on all of the controller's gains")
    p.add_argument("--random", type=int, default=0, metavar="N",
                   help="N random points, uniform in each axis's [min, max], instead of the grid")
    p.add_argument("--random-seed", type=int, default=0, help="seed of the random points (default: %(default)s)")
    p.add_argument("-p", dest="overrides", action="append", default=[], metavar="NAME:=VALUE",
                   help="a parameter for every run (as run_scenario.py -p)")
    p.add_argument("--samples", type=int, help="num_samples of every run (default: the scenario's)")
    p.add_argument("--scheduler", help="Dask scheduler address (default: $DASK_SCHEDULER_ADDRESS, else embedded)")
    p.add_argument("--workers", type=int, help="workers of the embedded cluster (default: one per core)")
    p.add_argument("--batch-size", type=int, help="runs per Dask task (default: >= 4 tasks per worker)")
    p.add_argument("--out", type=Path, default=None,
                   help=f"output directory (default: {DEFAULT_OUT}); with --rerun the re-run's directory (default: "
                   "reruns/row<ROW> beside RESULTS)")
    p.add_argument("--metric", help="main metric of the report (default: the scenario's first Table 2 row)")
    p.add_argument("--recorded-scores", action="store_true",
                   help="benchmark runs: score each run from its recorded y and qd (as a re-run does) instead of "
                        "the loop's online PES sums (NRPE and total 3 sigma equal to 1e-12 relative)")
    p.add_argument("--no-report", action="store_true", help="results only")
    p.add_argument("--no-progress", action="store_true", help="no progress bar")
    p.add_argument("--rerun", type=Path, metavar="RESULTS", help="re-run one row of RESULTS through the node graph")
    p.add_argument("--row", type=int, help="the row to re-run (with --rerun)")
    p.add_argument("--composed", action="store_true", help="re-run with all nodes in one process")
    args = p.parse_args(joined_negative_specs(argv))
    if args.rerun is None and args.out is None:
        args.out = DEFAULT_OUT
    if (args.rerun is None) != (args.row is None):
        p.error("--rerun and --row go together")
    if args.revolutions is not None and args.scenario != BENCHMARK_SCENARIO:
        p.error("--revolutions is for --scenario benchmark (use --samples)")
    if args.revolutions is not None and args.samples is not None:
        p.error("--revolutions and --samples: give one")
    for name in ("random", "samples", "workers", "batch_size", "revolutions"):
        value = getattr(args, name)
        if value is not None and value < (0 if name == "random" else 1):
            p.error(f"--{name.replace('_', '-')} must be >= {0 if name == 'random' else 1}, got {value}")
    return args


def make_plan(args: argparse.Namespace) -> SweepPlan:
    axes = []
    if args.inertia_error is not None:
        axes.append(parse_axis(INERTIA_ERROR, args.inertia_error))
    for text in args.lugre:
        name, sep, spec = text.partition("=")
        if not sep or name not in LUGRE_PARAMETERS:
            raise ConfigError(f"--lugre {text!r}: expected NAME=SPEC with NAME in {', '.join(LUGRE_PARAMETERS)}")
        axes.append(parse_axis(f"lugre.{name}", spec))
    if args.gain_scale is not None:
        axes.append(parse_axis(GAIN_SCALE, args.gain_scale))
    overrides = list(args.overrides)
    if args.samples is not None:
        overrides.append(f"num_samples:={args.samples}")
    if args.revolutions is not None:
        overrides.append(f"num_samples:={args.revolutions * SECTORS_PER_REVOLUTION}")
    benchmark = args.scenario == BENCHMARK_SCENARIO
    controllers = args.controllers or ",".join(controller_types(args.scenario))
    variations = args.plant_variations or ("nss" if benchmark else "paper")
    return SweepPlan(scenario=args.scenario, controllers=tuple(c.strip() for c in controllers.split(",")),
                     seeds=parse_seeds(args.seeds),
                     plant_variations=expand_variations([v.strip() for v in variations.split(",")]),
                     axes=tuple(axes), random=args.random, random_seed=args.random_seed,
                     overrides=tuple(overrides))


def rerun_directory(results: Path, row: int, out: Path | None) -> Path:
    """Where a re-run of a sweep row writes its run (bag, logs): --out, else reruns/row<ROW> beside the results."""
    return out if out is not None else results.parent / "reruns" / f"row{row}"


def rerun(args: argparse.Namespace) -> int:
    from hdd_tools.experiments.sweep.rerun import comparison_markdown, rerun_row
    from hdd_tools.rostools.graph_runner import RunFailed

    run_dir = rerun_directory(args.rerun, args.row, args.out)
    try:
        record, comparisons = rerun_row(args.rerun, args.row, run_dir, composed=args.composed)
    except RunFailed as exc:
        print(f"run_sweep: error: the re-run failed: {exc}", file=sys.stderr)
        return EXIT_FAILED
    print(comparison_markdown(record, comparisons), end="")
    print(f"bag: {run_dir / 'bag'}")
    differ = [c.metric for c in comparisons if not c.equal]
    if differ:
        print(f"run_sweep: the node graph differs from the sweep row in {', '.join(differ)}", file=sys.stderr)
        return EXIT_DIFFERS
    print("every metric equal to the sweep row (relative difference <= 1e-9)")
    return 0


def sweep(args: argparse.Namespace, argv: list[str]) -> int:
    from hdd_tools.experiments.sweep.results import write_results
    from hdd_tools.experiments.sweep.runner import SweepError, dask_client, run_sweep, scheduler_address

    from hdd_tools.experiments.sweep.tasks import metrics_of

    metrics = metrics_of(args.scenario)
    if args.metric is not None and args.metric not in metrics:
        raise ConfigError(f"--metric {args.metric!r}: must be one of {', '.join(metrics)}")
    plan = make_plan(args)
    runs = len(plan.runs())
    address = scheduler_address(args.scheduler)
    print(f"sweep: {runs} runs ({args.scenario}; {len(plan.plant_variations)} plant variation(s) x "
          f"{len(plan.points())} point(s) x {len(plan.controllers)} controller(s) x {len(plan.seeds)} seed(s)) on "
          f"{address or 'an embedded LocalCluster'}", file=sys.stderr)
    try:
        with dask_client(address, args.workers) as client:
            result = run_sweep(plan, client, args.batch_size, progress=not args.no_progress,
                               online=not args.recorded_scores)
    except SweepError as exc:
        print(f"run_sweep: error: {exc}", file=sys.stderr)
        return EXIT_FAILED
    rate = result.samples / result.wall_time
    info = {"plan": plan.describe(), "command": shlex.join(["python", "bringup_scripts/run_sweep.py", *argv]),
            "project_version": project_version(), "created": time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime()),
            "scheduler": address or "embedded", "workers": result.workers, "tasks": result.tasks,
            "wall_time_s": result.wall_time, "samples_per_second": rate}
    path = write_results(result.table, args.out / "results.parquet", info)
    print(f"sweep: {runs} runs, {result.samples} samples in {result.wall_time:.2f} s ({rate:,.0f} samples/s, "
          f"{result.workers} worker(s), {result.tasks} tasks) -> {path}", file=sys.stderr)
    if not args.no_report:
        from hdd_tools.experiments.sweep.report import write_report

        report = write_report(path, args.out, metric=args.metric)
        print(f"sweep: report {report}", file=sys.stderr)
    return 0


def _interrupt(signum: int, _frame: object) -> None:
    raise KeyboardInterrupt(signal.Signals(signum).name)


def main(argv: list[str] | None = None) -> int:
    argv = sys.argv[1:] if argv is None else argv
    args = parse_args(argv)
    previous = signal.signal(signal.SIGTERM, _interrupt)  # SIGTERM like Ctrl-C: the cluster is closed on the way out
    try:
        return rerun(args) if args.rerun is not None else sweep(args, argv)
    except (ConfigError, ResultsError) as exc:
        print(f"run_sweep: error: {exc}", file=sys.stderr)
        return EXIT_BAD_INPUT
    except KeyboardInterrupt:
        print("run_sweep: interrupted; no results written", file=sys.stderr)
        return EXIT_INTERRUPTED
    finally:
        signal.signal(signal.SIGTERM, previous)


if __name__ == "__main__":
    sys.exit(main())
