"""Command lines of the bringup scripts: run_fault_suite.py has its own help, not pytest's."""
from __future__ import annotations

import subprocess
import sys
from pathlib import Path

REPO = Path(__file__).resolve().parents[2]


def test_fault_suite_help_is_its_own() -> None:
    done = subprocess.run([sys.executable, str(REPO / "bringup_scripts" / "run_fault_suite.py"), "--help"],
                          capture_output=True, text=True, timeout=120)
    assert done.returncode == 0
    assert done.stdout.startswith("usage: run_fault_suite.py")
    assert "tests/graph/test_faults.py" in done.stdout and "slow" in done.stdout and "--collect-only" not in done.stdout


def test_fault_suite_refuses_an_unknown_option() -> None:
    done = subprocess.run([sys.executable, str(REPO / "bringup_scripts" / "run_fault_suite.py"), "--bogus"],
                          capture_output=True, text=True, timeout=120)
    assert done.returncode == 2 and "unrecognized arguments: --bogus" in done.stderr
