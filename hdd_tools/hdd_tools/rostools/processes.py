"""Child processes of the bringups, the benchmarks and the tests: stop one, and see which are alive (Linux /proc)."""
from __future__ import annotations

import os
import signal
import subprocess


def terminate(popen: subprocess.Popen, grace: float = 10.0, group: bool = False) -> int:
    """SIGTERM (a clean rclpy shutdown) to the process, or to its process group with ``group``; SIGKILL to its
    group after ``grace`` s. Its exit code (a negative signal number when a signal ended it)."""
    if popen.poll() is None:
        if group:
            os.killpg(popen.pid, signal.SIGTERM)
        else:
            popen.send_signal(signal.SIGTERM)
        try:
            popen.wait(grace)
        except subprocess.TimeoutExpired:
            os.killpg(popen.pid, signal.SIGKILL)
            popen.wait()
    return popen.returncode


def _stat_fields(pid: int | str) -> list[str]:
    """The fields of /proc/<pid>/stat after the command name: state, parent pid, ... (OSError when gone)."""
    with open(f"/proc/{pid}/stat", encoding="ascii", errors="replace") as f:
        return f.read().rsplit(")", 1)[1].split()


def alive(pid: int) -> bool:
    """Is the process running (not gone, not a zombie)?"""
    try:
        return _stat_fields(pid)[0] != "Z"
    except OSError:
        return False


def children(pid: int) -> dict[int, str]:
    """The living child processes of ``pid``: {pid: command line}."""
    found = {}
    for entry in filter(str.isdigit, os.listdir("/proc")):
        try:
            fields = _stat_fields(entry)
            if int(fields[1]) == pid and fields[0] != "Z":
                with open(f"/proc/{entry}/cmdline", "rb") as f:
                    found[int(entry)] = f.read().replace(b"\0", b" ").decode(errors="replace")
        except (OSError, IndexError, ValueError):
            continue
    return found
