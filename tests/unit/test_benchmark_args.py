"""The benchmarks refuse counts that would time nothing (0 rounds would end in a StatisticsError)."""
from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest

BENCHMARKS = Path(__file__).resolve().parents[2] / "benchmarks"


@pytest.mark.parametrize("script, args, message", [
    ("bench_lockstep.py", ["--rounds", "0"], "argument --rounds: must be at least 1, got 0"),
    ("bench_lockstep.py", ["--samples", "-5"], "argument --samples: must be at least 1, got -5"),
    ("bench_lockstep.py", ["--round-trips", "2.5"], "argument --round-trips: expected a whole number, got '2.5'"),
    ("bench_loop.py", ["--runs", "0"], "argument --runs: must be at least 1, got 0"),
])
def test_a_count_below_one_is_refused_before_anything_runs(script: str, args: list[str], message: str) -> None:
    done = subprocess.run([sys.executable, str(BENCHMARKS / script), *args], capture_output=True, text=True,
                          timeout=120)
    assert done.returncode == 2, done.stderr
    assert message in done.stderr, done.stderr
