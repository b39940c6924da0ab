#!/usr/bin/env python3
"""The fault tests (docs/faults.md), the slow ones included: every signal to every node, SIGTERM to the bringup at
several moments, the zero safe action.

    source bringup_scripts/env.sh && python bringup_scripts/run_fault_suite.py [-- PYTEST_ARGS ...]

It runs tests/graph/test_faults.py whole, the cases marked `slow` included (the README's test command runs them
too; `-m "not slow"` leaves them out of a quick run), about 2-3 minutes on a 2-core machine. Exit code: pytest's.
"""
from __future__ import annotations

import argparse
import os
import subprocess
import sys
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
SUITE = REPO / "tests" / "graph" / "test_faults.py"


def parse_args(argv: list[str]) -> argparse.Namespace:
    parser = argparse.ArgumentParser(
        prog="run_fault_suite.py", description=__doc__.split("\n\n")[0],
        epilog=f"Runs: python -m pytest -q {SUITE.relative_to(REPO)} [PYTEST_ARGS], the slow cases included. "
        "Arguments after -- go to pytest (e.g. -- -k sigterm -x). Exit code: pytest's "
        "(0 all passed, 1 some failed, 5 none selected).")
    parser.add_argument("-k", metavar="EXPR", help="only the tests matching EXPR (pytest -k)")
    parser.add_argument("-x", "--exitfirst", action="store_true", help="stop at the first failure (pytest -x)")
    parser.add_argument("pytest_args", nargs="*", metavar="PYTEST_ARGS", help="further pytest arguments, after --")
    return parser.parse_args(argv)


def main(argv: list[str]) -> int:
    args = parse_args(argv)
    extra = [*(["-k", args.k] if args.k else []), *(["-x"] if args.exitfirst else []), *args.pytest_args]
    env = {**os.environ, "PYTEST_DISABLE_PLUGIN_AUTOLOAD": "1"}
    cmd = [sys.executable, "-m", "pytest", "-q", str(SUITE), *extra]
    return subprocess.call(cmd, env=env, cwd=REPO)


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
