"""Helpers shared by the graph tests: wait for an event, a GraphRun in a background thread, what a bag holds.

Every wait is for an event (a condition that becomes true: a log line, messages on disk), bounded by a generous
limit that fails the test with what was awaited.
"""
from __future__ import annotations

import os
import signal
import subprocess
import sys
import threading
import time
from collections.abc import Callable
from pathlib import Path

from hdd_common.topics import FAULT, MEASUREMENT
from hdd_tools.bag import open_bag
from hdd_tools.rostools.graph_runner import GraphRun, Process

POLL = 0.02  # s: how often a condition is looked at


def ros2cli_lite(*args: str) -> list[str]:
    """The command line of `ros2 <args>` through our ros2cli stand-in, in this interpreter."""
    return [sys.executable, "-m", "hdd_tools.standins.ros2cli_lite", *args]


def start_logged(cmd: list[str], log: Path, env: dict[str, str]) -> subprocess.Popen:
    """Start ``cmd`` in a session of its own (its group can be signalled), output to ``log``, no stdin."""
    with open(log, "wb") as out:
        return subprocess.Popen(cmd, env=env, stdout=out, stderr=subprocess.STDOUT, stdin=subprocess.DEVNULL,
                                start_new_session=True)


def stop_groups(procs: list[subprocess.Popen], timeout: float = 60.0) -> None:
    """SIGTERM to the process group of each process still running, all first, then wait for each."""
    for proc in procs:
        if proc.poll() is None:
            os.killpg(proc.pid, signal.SIGTERM)
    for proc in procs:
        proc.wait(timeout)


def wait_for(condition: Callable[[], object], what: str, timeout: float = 60.0,
             running: Callable[[], bool] = lambda: True) -> None:
    """Until `condition()` holds; fails after `timeout`, or at once when `running()` turns false first."""
    deadline = time.monotonic() + timeout
    while not condition():
        if not running():
            raise AssertionError(f"the run ended before {what}")
        if time.monotonic() > deadline:
            raise AssertionError(f"timed out after {timeout:g} s waiting for {what}")
        time.sleep(POLL)


def recorded_measurements(bag: Path) -> int:
    """Measurements in the complete chunks of a bag being recorded (0 before its first chunk)."""
    try:
        info = open_bag(bag).topics.get(MEASUREMENT)
    except Exception:  # noqa: BLE001 - no file yet, or no complete chunk yet
        return 0
    return 0 if info is None else info.count


def wait_recorded(bag: Path, at_least: int = 1, timeout: float = 60.0,
                  running: Callable[[], bool] = lambda: True) -> int:
    """Until the recorder has written a chunk holding `at_least` measurements to disk: the loop runs (the
    controller answered), and a kill now leaves something to read. Returns how many are on disk."""
    found = [0]

    def enough() -> bool:
        found[0] = recorded_measurements(bag)
        return found[0] >= at_least

    wait_for(enough, f"{at_least} measurements on disk in {bag}", timeout, running)
    return found[0]


def fault_events(bag: Path, node: str | None = None, kinds: tuple[str, ...] | None = None) -> list:
    """The bag's /hdd/fault events (hdd_interfaces/msg/FaultEvent), of one node and of some kinds only."""
    from rclpy.serialization import deserialize_message

    from hdd_interfaces.msg import FaultEvent

    events = [deserialize_message(d, FaultEvent) for d in open_bag(bag).raw(FAULT).data]
    return [e for e in events if (node is None or e.node == node) and (kinds is None or e.kind in kinds)]


class BackgroundRun:
    """GraphRun.run() in a thread, so that the test can act on its processes (kill one, start a rogue) meanwhile."""

    def __init__(self, graph: GraphRun) -> None:
        self.graph, self.result, self.error = graph, None, None
        self.thread = threading.Thread(target=self._run, daemon=True)
        self.thread.start()

    def _run(self) -> None:
        try:
            self.result = self.graph.run()
        except BaseException as exc:  # noqa: BLE001 - reported by join()
            self.error = exc

    def _process(self, name: str) -> Process | None:
        return next((p for p in list(self.graph.processes) if p.name == name), None)

    def proc(self, name: str, timeout: float = 30.0) -> Process:
        wait_for(lambda: self._process(name) is not None, f"a {name} process", timeout)
        return self._process(name)

    def log_has(self, name: str, needle: str) -> bool:
        p = self._process(name)
        return p is not None and p.log.exists() and needle in p.log.read_text(errors="replace")

    def wait_log(self, name: str, needle: str, timeout: float = 30.0) -> None:
        wait_for(lambda: self.log_has(name, needle), f"{needle!r} in the {name} log", timeout)

    def wait_recorded(self, at_least: int = 1, timeout: float = 60.0) -> int:
        return wait_recorded(self.graph.run_dir / "bag", at_least, timeout, self.thread.is_alive)

    def join(self, timeout: float = 120.0):  # (RunResult | None, BaseException | None)
        self.thread.join(timeout)
        assert not self.thread.is_alive(), "run did not end"
        return self.result, self.error
