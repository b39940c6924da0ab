"""ros_runtime.CleanupWatchdog: a process whose exit code is decided ends even when its clean-up hangs.

Each case runs in a child process that arms the watchdog (limits shortened) and then hangs: in Python (the
watchdog's timer thread ends it with the decided code), or in one C call that never gives up the GIL (the timer
thread cannot run; faulthandler's thread, which needs no GIL, ends it with code 1)."""
from __future__ import annotations

import subprocess
import sys
import textwrap

import pytest

CHILD = textwrap.dedent('''
    import sys, time
    import hdd_common.ros.ros_runtime as rt
    rt.CLEANUP_LIMIT, rt.CLEANUP_BACKSTOP = 1.0, 2.0
    rt.CleanupWatchdog("child", lambda: 4)
    print("armed", flush=True)
    if sys.argv[1] == "python":
        time.sleep(600)
    else:
        sum(range(10 ** 13))  # one C loop holding the GIL for hours
''')


def run_child(hang: str) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-c", CHILD, hang], capture_output=True, text=True, timeout=120)


def test_a_python_hang_ends_with_the_decided_code_and_the_stacks():
    done = run_child("python")
    assert done.returncode == 4, done.stderr
    assert "armed" in done.stdout
    assert "[child] clean-up did not finish within 1 s; exiting with code 4" in done.stderr
    assert "time.sleep" in done.stderr or "line" in done.stderr  # faulthandler's stack lines


@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="faulthandler's watchdog thread: POSIX")
def test_a_hang_holding_the_gil_still_ends_the_process():
    done = run_child("gil")
    assert done.returncode == 1, done.stderr  # faulthandler's exit: the Python timer could not run
    assert "Timeout (0:00:02)!" in done.stderr, done.stderr
    assert "[child] clean-up did not finish" not in done.stderr
