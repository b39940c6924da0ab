#!/usr/bin/env python3
"""The slower fault tests (issue 6; docs/faults.md): every signal to every node, SIGTERM to the bringup at
several moments, the zero safe action, and 8 parallel runs compared bit for bit with the same runs one at a time.

    source bringup_scripts/env.sh && python bringup_scripts/run_fault_suite.py [pytest args]

It runs tests/graph/test_faults.py whole (the fast part runs in the normal suite too) with HDD_FAULT_SUITE=1,
about 2-3 minutes on the 2-core machine. Exit code: pytest's.
"""
from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]


def main(argv: list[str]) -> int:
    env = {**os.environ, "HDD_FAULT_SUITE": "1", "PYTEST_DISABLE_PLUGIN_AUTOLOAD": "1"}
    cmd = [sys.executable, "-m", "pytest", "-q", str(REPO / "tests" / "graph" / "test_faults.py"), *argv]
    return subprocess.call(cmd, env=env, cwd=REPO)


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
