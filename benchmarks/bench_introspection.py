#!/usr/bin/env python3
"""The first introspection calls on a running loop, through the daemon and without it: right answers and call times.

    source bringup_scripts/env.sh && python benchmarks/bench_introspection.py [--calls 20] [--json PATH]

Starts a loop as a user does (`ros2 run hdd_plant_pkg plant` and `ros2 run hdd_controller_pkg pd`, two processes,
on a ROS_DOMAIN_ID of its own), waits until the plant runs, and takes the reference answers with one direct call per
command given 10 s of discovery. Then, for each mode, from a cold start (no daemon running):
  * daemon: `ros2 node list`, `ros2 topic list`, `ros2 param list`, `ros2 action list`, in turn, --calls calls in all;
    the first finds no daemon and starts one, as a user's first call does;
  * --no-daemon: the same commands with `--no-daemon` (`ros2 action` has no daemon-less mode in ros2cli; here it
    takes the flag too).
Each call is a fresh process (our ros2cli_lite, HDD_FORCE_ROS2CLI_LITE=1) whose output is compared with the
reference. Prints, per mode, the number of right answers and each call's wall time (p50, max), and per command the
p50 through a warm daemon. The machine has 2 cores shared with other work: compare within one run, and repeat.
"""
from __future__ import annotations

import argparse
import json
import os
import signal
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

COMMANDS = {
    "node": ["node", "list"],
    "topic": ["topic", "list"],
    "param": ["param", "list"],
    "action": ["action", "list"],
}
REFERENCE_SPIN_S = "10"


def _cli(*args: str) -> list[str]:
    return [sys.executable, "-m", "hdd_tools.standins.ros2cli_lite", *args]


def ros2(env: dict[str, str], *args: str) -> tuple[float, subprocess.CompletedProcess]:
    t0 = time.monotonic()
    result = subprocess.run(_cli(*args), env=env, capture_output=True, text=True, timeout=180,
                            stdin=subprocess.DEVNULL)
    return time.monotonic() - t0, result


def start_loop(env: dict[str, str], logs: Path) -> list[subprocess.Popen]:
    procs = []
    for name, args in (("plant", ["run", "hdd_plant_pkg", "plant", "--ros-args", "-p", "num_samples:=2000000000"]),
                       ("controller", ["run", "hdd_controller_pkg", "pd"])):
        log = open(logs / f"{name}.log", "w")
        procs.append(subprocess.Popen(_cli(*args), env=env, stdout=log, stderr=subprocess.STDOUT,
                                      stdin=subprocess.DEVNULL, start_new_session=True))
    deadline = time.monotonic() + 120
    while "starting" not in (logs / "plant.log").read_text(errors="replace"):
        if time.monotonic() > deadline or any(p.poll() is not None for p in procs):
            raise SystemExit(f"the loop did not start (see {logs})")
        time.sleep(0.2)
    return procs


def stop(procs: list[subprocess.Popen]) -> None:
    for proc in procs:
        if proc.poll() is None:
            os.killpg(proc.pid, signal.SIGTERM)
    for proc in procs:
        try:
            proc.wait(30)
        except subprocess.TimeoutExpired:
            os.killpg(proc.pid, signal.SIGKILL)
            proc.wait()


def measure(env: dict[str, str], calls: int, reference: dict[str, str], no_daemon: bool) -> list[dict]:
    ros2(env, "daemon", "stop")
    rows = []
    names = list(COMMANDS)
    for i in range(calls):
        name = names[i % len(names)]
        args = [*COMMANDS[name], *(["--no-daemon"] if no_daemon else [])]
        seconds, result = ros2(env, *args)
        right = result.returncode == 0 and result.stdout == reference[name]
        rows.append({"call": i + 1, "command": " ".join(args), "seconds": round(seconds, 3), "right": right,
                     "lines": len(result.stdout.splitlines()), "expected_lines": len(reference[name].splitlines())})
        print(f"  {i + 1:2d} {'ok ' if right else 'BAD'} {seconds:6.2f} s  ros2 {' '.join(args)}"
              + ("" if right else f"  ({rows[-1]['lines']} of {rows[-1]['expected_lines']} lines)"), flush=True)
    return rows


def summary(rows: list[dict]) -> dict:
    times = [r["seconds"] for r in rows]
    return {"right": sum(r["right"] for r in rows), "calls": len(rows), "p50_s": round(statistics.median(times), 3),
            "max_s": round(max(times), 3), "first_s": times[0],
            "warm_p50_s": {name: round(statistics.median([r["seconds"] for r in rows[1:]
                                                          if r["command"].split()[0] == name] or [0.0]), 3)
                           for name in COMMANDS}}


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--calls", type=int, default=20, help="calls per mode (%(default)s)")
    parser.add_argument("--json", type=Path, help="write the figures here as JSON")
    args = parser.parse_args()

    from hdd_tools.rostools.ros_domain import take_free_domain

    domain, _fd = take_free_domain()
    env = dict(os.environ, ROS_DOMAIN_ID=str(domain), HDD_FORCE_ROS2CLI_LITE="1", HDD_ROS2_DAEMON_IDLE="60")
    env.setdefault("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
    logs = Path(tempfile.mkdtemp(prefix="bench_introspection_"))
    procs = start_loop(env, logs)
    try:
        reference = {}
        for name, command in COMMANDS.items():
            _, result = ros2(env, *command, "--no-daemon", "--spin-time", REFERENCE_SPIN_S)
            if result.returncode == 2:  # a `ros2 action` without --no-daemon (it never used a daemon)
                _, result = ros2(env, *command, "--spin-time", REFERENCE_SPIN_S)
            reference[name] = result.stdout
            print(f"reference `ros2 {' '.join(command)}`: {len(result.stdout.splitlines())} lines", flush=True)
        report = {"domain": domain}
        for mode, no_daemon in (("daemon", False), ("no_daemon", True)):
            print(f"{mode}:", flush=True)
            rows = measure(env, args.calls, reference, no_daemon)
            report[mode] = {"summary": summary(rows), "calls": rows}
            s = report[mode]["summary"]
            print(f"{mode}: {s['right']}/{s['calls']} right; first {s['first_s']:.2f} s, p50 {s['p50_s']:.2f} s, "
                  f"max {s['max_s']:.2f} s; later calls p50 per command {s['warm_p50_s']}", flush=True)
    finally:
        ros2(env, "daemon", "stop")
        stop(procs)
    if args.json:
        args.json.write_text(json.dumps(report, indent=2) + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
