#!/usr/bin/env python3
"""Run one scenario in composed mode: plant, controller and recorder nodes in ONE process on one EventsExecutor.

    python bringup_scripts/run_composed.py --scenario step --controller rise_nn -p rise.ks:=2000.0
    python bringup_scripts/run_composed.py --params-file my.yaml --out output/runs/mine --no-record

Same parameters as run_scenario.py (scenario file, then --params-file, then `-p [node:]name:=value`) and the same
bag contents as the multi-process graph; only the process layout differs. Run it in the project's environment:
`source bringup_scripts/env.sh` first.
"""
from __future__ import annotations

import argparse
import sys
from pathlib import Path

from hdd_tools.composed import run_composed
from hdd_tools.graph_runner import RunFailed
from hdd_tools.ros_domain import ensure_own_domain
from hdd_tools.run_config import SCENARIOS, ConfigError, build_run_config


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--scenario", default="step", choices=SCENARIOS, help="paper scenario (%(default)s)")
    parser.add_argument("--controller", choices=("rise_nn", "pd"), help="controller_type (default: from params)")
    parser.add_argument("--params-file", action="append", default=[], help="ROS params YAML (repeatable)")
    parser.add_argument("-p", "--param", action="append", default=[], metavar="[NODE:]NAME:=VALUE",
                        help="parameter override (repeatable)")
    parser.add_argument("--out", help="run directory (default output/runs/<scenario>_<controller>_Te<..>us_composed)")
    parser.add_argument("--no-record", action="store_true", help="do not record a bag")
    parser.add_argument("--executor", choices=("events", "single_threaded"), default="events",
                        help="rclpy executor shared by the nodes (%(default)s)")
    parser.add_argument("--timeout", type=float, default=300.0, help="wall-time limit of the run [s]")
    args = parser.parse_args(argv)
    ensure_own_domain()
    try:
        cfg = build_run_config(args.scenario, args.controller, args.params_file, args.param)
    except ConfigError as exc:
        print(f"run_composed: {exc}", file=sys.stderr)
        return 2
    run_dir = Path(args.out or Path("output") / "runs" / f"{cfg.name()}_composed")
    if (run_dir / "bag").exists() and not args.no_record:
        print(f"run_composed: {run_dir / 'bag'} exists; choose another --out or remove it", file=sys.stderr)
        return 2
    print(f"running {cfg.name()} composed: {cfg.num_samples} samples, "
          f"bag {'off' if args.no_record else run_dir / 'bag'}")
    try:
        result = run_composed(cfg, run_dir, record=not args.no_record, timeout=args.timeout,
                              executor_kind=args.executor)
    except RunFailed as exc:
        print(f"run_composed: FAILED: {exc}", file=sys.stderr)
        return 1
    except KeyboardInterrupt:
        print("run_composed: interrupted", file=sys.stderr)
        return 130
    print(f"done in {result.wall_time:.2f} s, lock-step {result.samples_per_second:.0f} samples/s"
          + (f", bag {result.bag}" if result.bag else ""))
    return 0


if __name__ == "__main__":
    sys.exit(main())
