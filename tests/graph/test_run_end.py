"""How a bringup ends: soon after the plant stops on a killed controller, with the bag complete; and a
bringup killed with SIGKILL leaves no node behind, the recorder still finalising its bag.

Only events are waited for (a log line, a process gone); the time from the fault to the end is printed, not
asserted (benchmarks/ and the report carry figures)."""
from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

from hdd_tools.bag import open_bag, read_series
from hdd_tools.rostools.processes import alive, children

from graph_helpers import wait_for, wait_recorded

REPO = Path(__file__).resolve().parents[2]
LIMIT = 180.0  # s: generous limits for every wait (the 2-core machine is shared)
LONG_RUN = ["--scenario", "step", "--controller", "rise_nn", "-p", "num_samples:=400000"]


def start_scenario(run_dir: Path, *extra: str) -> subprocess.Popen:
    cmd = [sys.executable, str(REPO / "bringup_scripts" / "run_scenario.py"), *LONG_RUN, *extra, "--out", str(run_dir)]
    return subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True, cwd=REPO,
                            stdin=subprocess.DEVNULL)


def plant_started(run_dir: Path) -> bool:
    log = run_dir / "logs" / "plant.log"
    return log.exists() and "starting 400000 samples" in log.read_text(errors="replace")


def three_nodes(runner: subprocess.Popen) -> dict[str, int]:
    wait_for(lambda: len(children(runner.pid)) == 3, "recorder, controller and plant", LIMIT)
    found = {}
    for pid, cmdline in children(runner.pid).items():
        name = next(n for n in ("recorder", "controller", "plant") if n in cmdline.split(" --")[0])
        found[name] = pid
    return found


def test_run_ends_soon_after_a_killed_controller_with_the_bag_complete(ros_domain: int, tmp_path: Path) -> None:
    run_dir = tmp_path / "run"
    runner = start_scenario(run_dir, "-p", "hdd_plant:fault.safe_action:=stop", "-p", "hdd_plant:command_timeout:=0.5")
    try:
        wait_for(lambda: plant_started(run_dir) or runner.poll() is not None, "the plant's first sample", LIMIT)
        assert runner.poll() is None, runner.stdout.read()
        nodes = three_nodes(runner)
        # The loop runs (the controller answered sample 0): killing it now is a command_timeout fault, not a
        # start-up failure (exit 3, seen when it was killed right after the plant's first measurement).
        wait_recorded(run_dir / "bag", timeout=LIMIT, running=lambda: runner.poll() is None)
        os.kill(nodes["controller"], signal.SIGKILL)
        log = run_dir / "logs" / "plant.log"
        wait_for(lambda: "fault command_timeout" in log.read_text(errors="replace") or runner.poll() is not None,
                 "the plant's fault", LIMIT)
        t_fault = time.monotonic()
        code = runner.wait(timeout=LIMIT)
        print(f"run_scenario ended {time.monotonic() - t_fault:.2f} s after the plant logged the fault")
    finally:
        if runner.poll() is None:
            runner.kill()
    out = runner.stdout.read()
    assert code == 1 and "plant exited with code 4 (stopped by a fault)" in out, out
    bag = open_bag(run_dir / "bag")
    assert not bag.truncated
    counts = {name: info.count for name, info in bag.topics.items()}
    # Independent oracle: the plant's fault event (in the bag) names the sample it waited for; it published
    # /clock, the measurement and its state for samples 0..k, and the controller answered at most 0..k-1.
    faults = read_series(bag, ["/hdd/fault"])["/hdd/fault"]
    k = int(faults["sample"][0])
    assert counts["/clock"] == counts["/hdd/measurement"] == counts["/hdd/plant_state"] == k + 1, counts
    assert 0 < counts["/hdd/command"] <= k and 0 < counts["/hdd/controller_state"] <= k, counts
    # The recorder ended by itself once it held all of that (not by the bringup's SIGTERM after the plant exited).
    recorder_log = (run_dir / "logs" / "recorder.log").read_text(errors="replace")
    assert f"holding the plant's samples 0..{k} and the fault event: recording complete" in recorder_log, recorder_log


def test_killed_bringup_leaves_no_node_and_a_finalised_bag(ros_domain: int, tmp_path: Path) -> None:
    run_dir = tmp_path / "run"
    runner = start_scenario(run_dir)
    nodes: dict[str, int] = {}
    try:
        wait_for(lambda: plant_started(run_dir) or runner.poll() is not None, "the plant's first sample", LIMIT)
        assert runner.poll() is None, runner.stdout.read()
        nodes = three_nodes(runner)
        runner.kill()
        runner.wait(timeout=LIMIT)
        for name, pid in nodes.items():
            wait_for(lambda pid=pid: not alive(pid), f"the {name} to end after its bringup died", LIMIT)
    finally:
        for pid in nodes.values():  # only if the test failed: nothing of ours left running
            if alive(pid):
                os.kill(pid, signal.SIGKILL)
    bag = open_bag(run_dir / "bag")
    assert (run_dir / "bag" / "metadata.yaml").exists() and not bag.truncated
    assert bag.topics["/hdd/measurement"].count > 0
