"""The compiled engine computes exactly what its Python source computes (one implementation, two speeds).

A child process runs the same runs with NUMBA_DISABLE_JIT=1 (every kernel interpreted, numba's prange a range) and
its trajectories must equal the compiled ones bit for bit.
"""
from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from hdd_common import jit
from hdd_tools.engine.run_config import build_run_config
from hdd_tools.engine.simulator import simulate

pytestmark = pytest.mark.skipif(not jit.ENABLED, reason="numba not installed or NUMBA_DISABLE_JIT=1")

CASES = [("step", "pd", []), ("sine", "rise_nn", []), ("disturbance", "rise_nn", ["nn.enabled:=false"]),
         ("inertia", "pid", ["anti_windup.strategy:=back_calculation"]),
         ("sine", "rise_nn", ["anti_windup.strategy:=conditional_integration", "noise.std:=1e-8"]),
         ("disturbance", "pid", ["anti_windup.strategy:=clamp", "input_disturbance.kind:=sine",
                                 "input_disturbance.frequency:=300.0"]),
         # The HDD benchmark plant (run_benchmark_loop) with a single-rate law and with its own two-command baseline.
         ("benchmark", "pd", ["benchmark.variation:=17"]), ("benchmark", "benchmark_baseline", [])]
FIELDS = ("y", "q", "q_dot", "z", "friction", "w_in", "w_out", "u", "u_raw", "e2", "mu", "nn_output", "weight_norm")

CHILD = """
import sys, numpy as np
from hdd_tools.engine.run_config import build_run_config
from hdd_tools.engine.simulator import simulate
from hdd_tools.engine.batch_simulator import simulate_batch
cases = {cases!r}
out = {{}}
runs = [build_run_config(s, c, overrides=["num_samples:=300", *o]).physics() for s, c, o in cases]
for i, run in enumerate(runs):
    tr = simulate(*run)
    for f in {fields!r}:
        out[f"{{i}}_{{f}}"] = getattr(tr, f)
bt = simulate_batch(runs[:2])
out["batch_y"] = bt.y
np.savez(sys.argv[1], **out)
"""


def test_whole_runs_compiled_equal_interpreted(tmp_path: Path) -> None:
    target = tmp_path / "interpreted.npz"
    env = {**os.environ, "NUMBA_DISABLE_JIT": "1"}
    subprocess.run([sys.executable, "-c", CHILD.format(cases=CASES, fields=FIELDS), str(target)], env=env,
                   check=True, timeout=600)
    ref = np.load(target)
    runs = [build_run_config(s, c, overrides=["num_samples:=300", *o]).physics() for s, c, o in CASES]
    for i, run in enumerate(runs):
        tr = simulate(*run)
        for f in FIELDS:
            assert np.array_equal(getattr(tr, f), ref[f"{i}_{f}"]), f"case {CASES[i]} field {f}"
    assert np.isfinite(ref["batch_y"]).all()
