#!/usr/bin/env python3
"""How long a bringup takes to end after its controller is killed. Not a test.

    source bringup_scripts/env.sh && python benchmarks/bench_run_end.py [--runs 5]

Each run: `run_scenario.py --scenario step --controller rise_nn -p num_samples:=400000
-p hdd_plant:fault.safe_action:=stop -p hdd_plant:command_timeout:=0.5`; once the loop runs (the recorder wrote
its first chunk to disk: the controller answered, so its death is a command_timeout fault, not a start-up
failure), the controller is SIGKILLed; measured from the moment the plant's log shows the fault (command_timeout) to the
exit of run_scenario.py, and to the exits of the plant and the recorder. Also checks each bag against the fault
event it holds (clock, measurement and plant state for samples 0..k). Prints p50 and max of the runs and the load
average (the machine is shared: repeat, compare within one run).
"""
from __future__ import annotations

import argparse
import os
import signal
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from hdd_tools.bag import open_bag, read_series
from hdd_tools.rostools.processes import alive, children
from hdd_tools.rostools.ros_domain import ensure_own_domain

REPO = Path(__file__).resolve().parents[1]
CMD = [sys.executable, str(REPO / "bringup_scripts" / "run_scenario.py"), "--scenario", "step", "--controller",
       "rise_nn", "-p", "num_samples:=400000", "-p", "hdd_plant:fault.safe_action:=stop",
       "-p", "hdd_plant:command_timeout:=0.5"]


def _children(pid: int) -> dict[str, int]:
    found = {}
    for child, cmdline in children(pid).items():
        head = cmdline.split(" --")[0]
        for name in ("recorder", "controller", "plant"):
            if name in head:
                found[name] = child
    return found


FIRST_CHUNK = 200_000  # bytes of the .mcap file: more than its header, so the loop has run samples


def _wait(condition, runner: subprocess.Popen, what: str) -> None:
    while not condition():
        if runner.poll() is not None:
            raise RuntimeError(f"run_scenario ended (code {runner.returncode}) before {what}")
        time.sleep(0.005)


def _bag_bytes(bag: Path) -> int:
    return sum(f.stat().st_size for f in bag.glob("*.mcap")) if bag.is_dir() else 0


def one_run(run_dir: Path) -> dict[str, float]:
    runner = subprocess.Popen([*CMD, "--out", str(run_dir)], stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
                              cwd=REPO)
    log = run_dir / "logs" / "plant.log"
    nodes: dict[str, int] = {}
    try:
        _wait(lambda: _bag_bytes(run_dir / "bag") > FIRST_CHUNK, runner, "the loop ran")
        _wait(lambda: len(nodes.update(_children(runner.pid)) or nodes) >= 3, runner, "three nodes were seen")
        os.kill(nodes["controller"], signal.SIGKILL)
        _wait(lambda: "fault command_timeout" in log.read_text(errors="replace"), runner, "the plant's fault")
        t_fault = time.monotonic()
        ends: dict[str, float] = {}
        while runner.poll() is None:
            for name in ("plant", "recorder"):
                if name not in ends and not alive(nodes[name]):
                    ends[name] = time.monotonic() - t_fault
            time.sleep(0.005)
        ends["run_scenario"] = time.monotonic() - t_fault
    finally:
        if runner.poll() is None:
            runner.kill()
    bag = open_bag(run_dir / "bag")
    k = int(read_series(bag, ["/hdd/fault"])["/hdd/fault"]["sample"][0])
    counts = {name: info.count for name, info in bag.topics.items()}
    ends["bag_complete"] = float(counts["/clock"] == counts["/hdd/measurement"] == counts["/hdd/plant_state"] == k + 1
                                 and not bag.truncated)
    # The controller answered samples 0..k-1 (the plant got those commands); how many the recorder missed.
    ends["commands_missing"] = float(k - counts.get("/hdd/command", 0))
    return ends


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--runs", type=int, default=5)
    args = parser.parse_args(argv)
    ensure_own_domain()
    load0 = os.getloadavg()[0]
    results = []
    with tempfile.TemporaryDirectory() as tmp:
        for i in range(args.runs):
            results.append(one_run(Path(tmp) / f"run{i}"))
            print(f"run {i}: " + ", ".join(f"{k} {v:.2f}" for k, v in results[-1].items()), flush=True)
    for key in ("plant", "recorder", "run_scenario"):
        values = [r[key] for r in results if key in r]
        print(f"fault -> {key} exit: p50 {statistics.median(values):.2f} s, max {max(values):.2f} s "
              f"({len(values)} runs)")
    print(f"bags complete: {sum(int(r['bag_complete']) for r in results)}/{len(results)}; "
          f"load average {load0:.1f} -> {os.getloadavg()[0]:.1f} (2 cores)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
