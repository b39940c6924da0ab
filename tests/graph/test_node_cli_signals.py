"""The node executables from a user's shell: --help without starting ROS, arguments outside --ros-args
refused, and a clean stop (no traceback, exit 0) for any number of SIGINT/SIGTERM."""
from __future__ import annotations

import os
import queue
import signal
import subprocess
import threading
import time

import pytest
from hdd_tools.rostools.graph_runner import executable

START_LIMIT = 120.0  # s: generous, the 2-core machine is shared


class Output:
    """A process's merged stdout/stderr, read by a thread; `wait_for` blocks until a line contains a text."""

    def __init__(self, proc: subprocess.Popen) -> None:
        self.lines: list[str] = []
        self._queue: queue.Queue[str | None] = queue.Queue()
        threading.Thread(target=self._read, args=(proc,), daemon=True).start()

    def _read(self, proc: subprocess.Popen) -> None:
        for line in proc.stdout:
            self._queue.put(line)
        self._queue.put(None)

    def wait_for(self, text: str, limit: float = START_LIMIT) -> bool:
        end = time.monotonic() + limit
        while time.monotonic() < end:
            try:
                line = self._queue.get(timeout=0.5)
            except queue.Empty:
                continue
            if line is None:
                return False
            self.lines.append(line)
            if text in line:
                return True
        return False

    def rest(self) -> str:
        while True:
            line = self._queue.get(timeout=START_LIMIT)
            if line is None:
                return "".join(self.lines)
            self.lines.append(line)


def start(cmd: list[str]) -> tuple[subprocess.Popen, Output]:
    proc = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True,
                            stdin=subprocess.DEVNULL, start_new_session=True,
                            env={**os.environ, "PYTHONUNBUFFERED": "1"})
    return proc, Output(proc)


NODES = [("hdd_controller_pkg", "rise_nn", "hdd_controller"), ("hdd_controller_pkg", "pd", "hdd_controller"),
         ("hdd_controller_pkg", "controller", "hdd_controller"), ("hdd_plant_pkg", "plant", "hdd_plant")]


@pytest.mark.parametrize("package, name, node", NODES)
def test_help_does_not_start_the_node(ros_domain: int, package: str, name: str, node: str) -> None:
    done = subprocess.run(["ros2", "run", package, name, "--help"], capture_output=True, text=True, timeout=120)
    assert done.returncode == 0, done.stderr
    assert done.stdout.startswith(f"usage: ros2 run {package} {name} ")
    for section in ("parameters:", "topics:", "exit codes:", f"Node /{node}."):
        assert section in done.stdout
    assert "[INFO]" not in done.stdout + done.stderr  # no ROS logging: rclpy was never initialised
    assert "sample_time" in done.stdout and "double  default 5e-05 s" in done.stdout


def test_recorder_help_has_exit_codes() -> None:
    done = subprocess.run(["ros2", "run", "hdd_tools", "recorder", "--help"], capture_output=True, text=True,
                          timeout=120)
    assert done.returncode == 0 and "Exit codes" in done.stdout


@pytest.mark.parametrize("args", [["-p", "controller_type:=pd"], ["controller_type:=pd"], ["extra"],
                                  ["--ros-args", "-p", "u_max:=2.0", "--", "extra"]])
def test_unused_arguments_refused(ros_domain: int, args: list[str]) -> None:
    done = subprocess.run([executable("hdd_controller_pkg", "controller"), *args], capture_output=True, text=True,
                          timeout=120)
    assert done.returncode == 2
    lines = done.stderr.strip().splitlines()
    assert len(lines) == 1 and "unused argument" in lines[0], done.stderr
    assert "ready" not in done.stdout + done.stderr


def send_signals(proc: subprocess.Popen, sig: int, count: int, group: bool) -> None:
    for _ in range(count):
        if proc.poll() is not None:
            break
        if group:  # like a Ctrl-C in a terminal: the `ros2 run` wrapper and the node both get it
            os.killpg(proc.pid, sig)
        else:
            proc.send_signal(sig)
        time.sleep(0.02)  # spread them over the node's shutdown


def signalled_once_ready(cmd: list[str], ready: str, sig: int, count: int, group: bool) -> tuple[int, str]:
    """Start ``cmd``, wait for its ``ready`` line, send ``count`` signals; its exit code and all it printed."""
    proc, out = start(cmd)
    try:
        assert out.wait_for(ready), "".join(out.lines)
        send_signals(proc, sig, count, group=group)
        code = proc.wait(timeout=120)
    finally:
        if proc.poll() is None:
            os.killpg(proc.pid, signal.SIGKILL)
    return code, out.rest()


@pytest.mark.parametrize("count", [1, 2, 5])
def test_controller_stops_cleanly_for_any_number_of_sigints(ros_domain: int, count: int) -> None:
    code, text = signalled_once_ready(["ros2", "run", "hdd_controller_pkg", "pd"], "pd controller ready",
                                      signal.SIGINT, count, group=True)
    assert "Traceback" not in text and "KeyboardInterrupt" not in text, text
    assert code == 0, text
    assert "[hdd_controller] stopped before its first sample" in text  # not "at sample None"


@pytest.mark.parametrize("count", [1, 2, 5])
def test_plant_alone_says_it_waits_and_stops_cleanly_for_sigterms(ros_domain: int, count: int) -> None:
    # said at once, not after startup_timeout (30 s)
    code, text = signalled_once_ready([executable("hdd_plant_pkg", "plant")], "waiting for a controller on /hdd/command",
                                      signal.SIGTERM, count, group=False)
    assert "Traceback" not in text, text
    assert code == 0, text
