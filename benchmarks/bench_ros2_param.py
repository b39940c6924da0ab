#!/usr/bin/env python3
"""Wall time of each `ros2 param` call (our ros2cli_lite), with and without its daemon, while a loop runs. Not a test.

    source bringup_scripts/env.sh && python benchmarks/bench_ros2_param.py [--calls 10] [--json PATH]

Starts a long PD run (plant + controller as two processes, no recorder, `run_graph` on a ROS_DOMAIN_ID of its own),
then times, one after the other, each command as a user types it (`ros2 param ...` through the installed `ros2`
fallback, a fresh process each time):
  * `--no-daemon`: each call makes its own node and discovers the graph;
  * daemon: the first call spawns the daemon (`ros2 daemon start` here, not timed), each later call is a thin
    client of it.
Commands: get, set (a gain, put back), list, describe, dump of /hdd_controller. Prints p50 / max per command and
mode and the ratio no-daemon / daemon; ends the run with `ros2 param set /hdd_plant num_samples 1`.
The machine has 2 cores shared with other work: compare within one run, and repeat.
"""
from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
import tempfile
import threading
import time
from pathlib import Path

COMMANDS = {
    "get": ["get", "/hdd_controller", "pd.kp"],
    "set": ["set", "/hdd_controller", "pd.kp", "2.0e+07"],  # the PD default: the loop is unchanged
    "list": ["list", "/hdd_controller"],
    "describe": ["describe", "/hdd_controller", "pd.kp"],
    "dump": ["dump", "/hdd_controller"],
}


def ros2(env: dict[str, str], *args: str) -> tuple[float, subprocess.CompletedProcess]:
    t0 = time.monotonic()
    result = subprocess.run(["ros2", *args], env=env, capture_output=True, text=True, timeout=120)
    return time.monotonic() - t0, result


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--calls", type=int, default=10, help="calls per command and mode (%(default)s)")
    parser.add_argument("--json", type=Path, help="write the figures here as JSON")
    args = parser.parse_args()

    from hdd_tools.engine.run_config import build_run_config
    from hdd_tools.rostools.graph_runner import run_graph
    from hdd_tools.rostools.ros_domain import take_free_domain

    domain, _fd = take_free_domain()
    os.environ["ROS_DOMAIN_ID"] = str(domain)
    os.environ.setdefault("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
    env = dict(os.environ, HDD_FORCE_ROS2CLI_LITE="1", HDD_ROS2_DAEMON_IDLE="60")
    run_dir = Path(tempfile.mkdtemp(prefix="bench_ros2_param_")) / "run"
    cfg = build_run_config("step", "pd", overrides=["num_samples:=5000000"])
    result: dict = {}
    thread = threading.Thread(target=lambda: result.update(run=run_graph(cfg, run_dir, record=False, timeout=1800)),
                              daemon=True)
    thread.start()
    plant_log = run_dir / "logs" / "plant.log"
    deadline = time.monotonic() + 120
    while not (plant_log.exists() and "starting" in plant_log.read_text(errors="replace")):
        if time.monotonic() > deadline or not thread.is_alive():
            print("the loop did not start", file=sys.stderr)
            return 1
        time.sleep(0.1)
    load_before = os.getloadavg()
    times: dict[str, dict[str, list[float]]] = {"no_daemon": {}, "daemon": {}}
    ros2(env, "daemon", "stop")
    for mode in ("no_daemon", "daemon"):
        if mode == "daemon":
            ros2(env, "daemon", "start")
        extra = ["--no-daemon"] if mode == "no_daemon" else []
        for name, command in COMMANDS.items():
            for _ in range(args.calls):
                seconds, answer = ros2(env, "param", *command, *extra)
                if answer.returncode != 0 or (name == "set" and "successful" not in answer.stdout):
                    print(f"{name} failed: {answer.stderr.strip()}", file=sys.stderr)
                    return 1
                times[mode].setdefault(name, []).append(seconds)
    load_after = os.getloadavg()
    ros2(env, "param", "set", "/hdd_plant", "num_samples", "1")  # ends the run at its next sample
    ros2(env, "daemon", "stop")
    thread.join(120)

    rows = []
    print(f"ros2 param wall time per call [s], {args.calls} calls each, while a PD loop runs "
          f"(load average {load_before[0]:.2f} -> {load_after[0]:.2f})")
    print("| command | no daemon p50 | no daemon max | daemon p50 | daemon max | p50 ratio |")
    print("|---|---|---|---|---|---|")
    for name in COMMANDS:
        direct, warm = times["no_daemon"][name], times["daemon"][name]
        row = {"command": "ros2 param " + " ".join(COMMANDS[name]), "no_daemon_p50": statistics.median(direct),
               "no_daemon_max": max(direct), "daemon_p50": statistics.median(warm), "daemon_max": max(warm)}
        row["ratio_p50"] = row["no_daemon_p50"] / row["daemon_p50"]
        rows.append(row)
        print(f"| {name} | {row['no_daemon_p50']:.3f} | {row['no_daemon_max']:.3f} | {row['daemon_p50']:.3f} "
              f"| {row['daemon_max']:.3f} | {row['ratio_p50']:.1f} |")
    loop = result.get("run")
    if loop is not None:
        print(f"loop: {loop.samples_per_second:.0f} samples/s over the run")
    if args.json:
        args.json.write_text(json.dumps({"calls": args.calls, "rows": rows, "load_before": load_before,
                                         "load_after": load_after, "times": times}, indent=1))
    return 0


if __name__ == "__main__":
    sys.exit(main())
