#!/usr/bin/env python3
"""Run one scenario through the node graph (plant, controller and recorder as separate processes).

    python bringup_scripts/run_scenario.py --scenario step --controller rise_nn -p rise.ks:=2000.0
    python bringup_scripts/run_scenario.py --params-file my.yaml --out output/runs/mine --no-record
    python bringup_scripts/run_scenario.py --scenario step --controller pd --composed   # one process
    python bringup_scripts/run_scenario.py --scenario step --controller pd --live -p num_samples:=400000
        # + live view: Foxglove at ws://127.0.0.1:8765, plot page http://127.0.0.1:8080/ (docs/live-view.md)
    sudo -E python bringup_scripts/run_scenario.py --two-hosts   # plant and controller in two network namespaces
        # joined by a veth pair, DDS over UDP only (root; docs/two-hosts.md)

Parameters: the scenario file (hdd_tools/config/<scenario>.yaml), then each --params-file (ROS layout:
`hdd_plant:` / `hdd_controller:` / `/**:` sections with `ros__parameters`), then each `-p [node:]name:=value`.
Prints what happened and exits non-zero if anything failed (after stopping every process it started): 1 a failed
run, 2 bad arguments, 3 no room on the disk for the run's bag (checked before the run starts, against the bag size
the run is expected to need), 130 interrupted.
Run it in the project's environment: `source bringup_scripts/env.sh` first.
"""
from __future__ import annotations

import argparse
import gc
import shlex
import sys
from pathlib import Path

from hdd_controller_pkg.parameters import CONTROLLER_TYPES
from hdd_tools.bag.space import check_free_space, disk_full_message, is_disk_full
from hdd_tools.rostools.graph_runner import RunFailed, run_graph
from hdd_tools.rostools.ros_domain import ensure_own_domain, user_domain
from hdd_tools.engine.run_config import OTHER_SCENARIOS, SCENARIOS, ConfigError, build_run_config

EXIT_DISK_FULL = 3  # as the recorder's own exit code on a full disk


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--scenario", default="step", choices=(*SCENARIOS, *OTHER_SCENARIOS),
                        help="paper scenario, or benchmark: the HDD benchmark plant (%(default)s)")
    parser.add_argument("--controller", choices=CONTROLLER_TYPES,
                        help="controller_type (default: from params; benchmark_baseline and state_space: --scenario "
                        "benchmark only)")
    parser.add_argument("--params-file", action="append", default=[], help="ROS params YAML (repeatable)")
    parser.add_argument("-p", "--param", action="append", default=[], metavar="[NODE:]NAME:=VALUE",
                        help="parameter override (repeatable)")
    parser.add_argument("--out", help="run directory (default output/runs/<scenario>_<controller>_Te<..>us)")
    parser.add_argument("--no-record", action="store_true", help="do not record a bag")
    parser.add_argument("--composed", action="store_true",
                        help="plant, controller and recorder as nodes of ONE process on one executor")
    parser.add_argument("--executor", choices=("events", "single_threaded"), default="single_threaded",
                        help="with --composed: the rclpy executor shared by the nodes (%(default)s)")
    parser.add_argument("--no-intra-process", action="store_true",
                        help="with --composed: send the loop topics through the middleware too (default: in-process)")
    parser.add_argument("--live", action="store_true",
                        help="also run the live view (`ros2 run hdd_tools live_view`) while the loop runs")
    parser.add_argument("--live-args", default="", metavar="'ARGS'",
                        help="with --live: arguments of the live view, e.g. '--port 9000 --http-port -1'")
    parser.add_argument("--two-hosts", choices=("static", "subnet"), nargs="?", const="static",
                        help="plant (and recorder) and controller in two network namespaces joined by a veth pair, "
                        "DDS over UDPv4 only; discovery: ROS_STATIC_PEERS + SUBNET (static, the default) or "
                        "SUBNET multicast only (needs root; docs/two-hosts.md)")
    parser.add_argument("--timeout", type=float, default=300.0, help="wall-time limit of the run [s]")
    parser.add_argument("--private-domain", action="store_true",
                        help="take a free private ROS_DOMAIN_ID (printed) unless ROS_DOMAIN_ID is set, for runs in "
                        "parallel; default: ROS_DOMAIN_ID, or domain 0 when unset, as `ros2 launch` does")
    args = parser.parse_args(argv)
    domain = ensure_own_domain("run_scenario") if args.private_domain else user_domain()
    try:
        cfg = build_run_config(args.scenario, args.controller, args.params_file, args.param)
    except ConfigError as exc:
        print(f"run_scenario: {exc}", file=sys.stderr)
        return 2
    run_dir = Path(args.out or Path("output") / "runs" / (cfg.name() + ("_composed" if args.composed else "")))
    if (run_dir / "bag").exists() and not args.no_record:
        print(f"run_scenario: {run_dir / 'bag'} exists; choose another --out or remove it", file=sys.stderr)
        return 2
    if not args.no_record:
        no_room = check_free_space(run_dir, cfg.num_samples, cfg.controller_type)
        if no_room is not None:
            print(f"run_scenario: {no_room}", file=sys.stderr)
            return EXIT_DISK_FULL
    if args.two_hosts and (args.composed or args.live):
        print("run_scenario: --two-hosts runs separate processes; it does not combine with --composed or --live",
              file=sys.stderr)
        return 2
    layout = "composed, one process" if args.composed else "separate processes"
    if args.two_hosts:
        layout = f"two hosts: network namespaces, UDPv4, discovery {args.two_hosts}"
    live = None
    if args.live:
        from hdd_tools.rostools.live_view.launch import start_live_view

        try:
            live = start_live_view(run_dir / "logs" / "live_view.log", shlex.split(args.live_args))
        except RuntimeError as exc:
            print(f"run_scenario: {exc}", file=sys.stderr)
            return 2
        print(f"live view: Foxglove WebSocket {live.ws_url}" + (f", plot page {live.page_url}" if live.page_url else ""))
    print(f"running {cfg.name()} ({layout}) on ROS_DOMAIN_ID={domain}: {cfg.num_samples} samples, "
          f"bag {'off' if args.no_record else run_dir / 'bag'}")
    try:
        if args.composed:
            from hdd_tools.rostools.composed import run_composed

            result = run_composed(cfg, run_dir, record=not args.no_record, timeout=args.timeout,
                                  executor_kind=args.executor, intra_process=not args.no_intra_process)
        elif args.two_hosts:
            from hdd_tools.rostools.two_hosts import TwoHosts, TwoHostsError

            try:
                with TwoHosts(discovery=args.two_hosts) as hosts:
                    result = run_graph(cfg, run_dir, record=not args.no_record, timeout=args.timeout, wrap=hosts.wrap)
            except TwoHostsError as exc:
                print(f"run_scenario: --two-hosts: {exc}", file=sys.stderr)
                return 2
        else:
            result = run_graph(cfg, run_dir, record=not args.no_record, timeout=args.timeout)
    except RunFailed as exc:
        print(f"run_scenario: FAILED: {exc}", file=sys.stderr)
        return 1
    except KeyboardInterrupt as exc:
        print(f"run_scenario: interrupted ({exc}); every process stopped", file=sys.stderr)
        return 130
    except OSError as exc:
        if not is_disk_full(exc):
            raise
        print(f"run_scenario: {disk_full_message(exc.filename or run_dir, 'run files')}", file=sys.stderr)
        return EXIT_DISK_FULL
    finally:
        if live is not None:
            live.stop()
    print(f"done in {result.wall_time:.2f} s, lock-step {result.samples_per_second:.0f} samples/s, round trip p50 "
          f"{result.round_trip_us[0]:.0f} us p99 {result.round_trip_us[1]:.0f} us"
          + (f", bag {result.bag}" if result.bag else ""))
    return 0


if __name__ == "__main__":
    code = main()
    gc.freeze()  # every process and file is closed: skip the interpreter's full collection at exit (~0.5 s)
    sys.exit(code)
