"""The benchmarks' C reference (benchmarks/c_reference) computes what the engine computes, bit for bit: its rates
are a fair yardstick, not a loop that does less. Skipped where there is no C compiler."""
from __future__ import annotations

import sys
from pathlib import Path

import numpy as np
import pytest

sys.path.insert(0, str(Path(__file__).resolve().parents[2] / "benchmarks"))
import c_reference

from hdd_controller_pkg import kernels as ck
from hdd_plant_pkg.benchmark.parameter_sets import TRACK_PITCH
from hdd_tools.engine.batch_simulator import simulate_batch
from hdd_tools.engine.benchmark_runs import baseline_model, pack_benchmark_runs, run_benchmark_batch
from hdd_tools.engine.packing import pack_runs
from hdd_tools.engine.run_config import build_run_config
from hdd_tools.experiments.sweep.plan import BENCHMARK_SCENARIO

pytestmark = pytest.mark.skipif(c_reference.load() is None, reason=c_reference.why_not() or "no C reference")


@pytest.mark.parametrize("law", ["pd", "rise_nn"])
@pytest.mark.parametrize("threads", [1, 2])
def test_the_c_lugre_loop_gives_the_engines_bits(law: str, threads: int) -> None:
    base = build_run_config("step", law, overrides=["num_samples:=300"]).physics()
    # 70 runs: a full block of 64 and a partial one; seeds and an inertia error that differ per run.
    runs = [({**base[0], "noise.seed": s, "inertia_error": 0.1 * (s % 5)}, base[1]) for s in range(70)]
    bt = simulate_batch(runs)
    rec = c_reference.lugre(pack_runs(runs), law, threads=threads)
    for name, series in zip(("y", "u", "q", "q_dot", "z"), rec):
        engine = getattr(bt, name)
        assert np.all(np.isfinite(engine))
        assert engine.tobytes() == series.tobytes(), name


def test_the_c_benchmark_loop_gives_the_engines_bits() -> None:
    p, c = build_run_config(BENCHMARK_SCENARIO, "benchmark_baseline", overrides=["num_samples:=1500"]).physics()
    runs = [({**p, "benchmark.variation": v, "benchmark.seed": 1 + v % 3}, c) for v in range(30)]
    result = run_benchmark_batch(runs, None, False, 1)
    packed = pack_benchmark_runs(runs, None)
    cp = packed.controller_parameters
    rec = c_reference.benchmark(packed.batch, baseline_model(), cp[0, ck.C_TE], cp[0, ck.C_REF_STEP_TIME],
                                cp[0, ck.C_REF_TARGET], TRACK_PITCH, threads=2)
    y = result.records.plant_series("y")
    assert np.all(np.isfinite(y)) and np.std(y) > 0.0
    assert y.tobytes() == rec[0].tobytes()
    assert np.ascontiguousarray(result.commands[:, :, 0]).tobytes() == rec[1].tobytes()


def test_the_c_reference_refuses_what_it_does_not_compute() -> None:
    base = build_run_config("step", "pd", overrides=["num_samples:=10",
                                                     "input_disturbance.kind:=constant"]).physics()
    with pytest.raises(ValueError, match="input disturbance"):
        c_reference.lugre(pack_runs([base]), "pd")
