"""Many runs of the lock-step loop at once, on the engine's compiled loop (hdd_tools.engine.loop).

Each run is stepped by the same kernel functions as a single run and as the nodes, so row i of a batch equals
``simulate(*runs[i])`` bit for bit, whatever the batch size, the order of the runs or the number of threads.
Runs are independent: ``workers`` threads take them in parallel (numba's prange).

    from hdd_tools.engine.batch_simulator import simulate_batch
    runs = [build_run_config("step", "pd", overrides=[f"noise.seed:={s}"]).physics() for s in range(1000)]
    bt = simulate_batch(runs)          # bt.y.shape == (1000, 400)

Restrictions: every run of a batch has the same sample_time, number of samples and NN size (nn.neurons); laws
may be mixed. No run-time parameter changes (simulate() has them).
"""
from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from hdd_common.jit import set_threads
from hdd_controller_pkg import kernels as ck
from hdd_plant_pkg.benchmark.parameter_sets import SAMPLE_TIME
from hdd_tools.engine.benchmark_runs import is_benchmark, run_benchmark_batch
from hdd_tools.engine.loop import run_loop
from hdd_tools.engine.packing import RunValues, pack_runs
from hdd_tools.engine.records import Records
from hdd_tools.engine.trajectory import BatchTrajectory, series_fields

__all__ = ["BatchTrajectory", "simulate_batch"]


def simulate_batch(runs: Sequence[RunValues], num_samples: int | None = None,
                   keep_weights: bool = False, workers: int = 1,
                   fields: Sequence[str] | None = None) -> BatchTrajectory:
    """Run every (plant_values, controller_values) of ``runs`` for ``num_samples`` (default: the runs' common
    plant num_samples) and return all trajectories; row i equals ``simulate(*runs[i], num_samples)`` (a diverged
    run's row is NaN from its ``diverged_at`` sample on, where simulate raises).

    ``workers``: threads that take the runs in parallel; it changes no value. ``fields``: the series to record
    (names of hdd_plant_pkg.kernels.MEASUREMENT_FIELDS and hdd_controller_pkg.kernels.OUTPUT_FIELDS; None: every
    one); the others read NaN (saturated: False), and the recorded ones keep their bits. The HDD benchmark plant's
    runs record every field."""
    if int(workers) < 1:
        raise ValueError(f"workers must be >= 1, got {workers}")
    if runs and is_benchmark(runs[0][0]):
        result = run_benchmark_batch(runs, num_samples, keep_weights, int(workers))
        return _trajectories(result.records, result.controller_types, SAMPLE_TIME, result.controller_state,
                             result.nn_size, keep_weights, result.commands)
    packed = pack_runs(runs, num_samples)
    N, n = packed.num_runs, packed.num_samples
    records = Records.allocate(N, n, packed.nn_size, keep_weights, fields)
    set_threads(int(workers))
    cs = packed.controller_state
    run_loop(packed.plant_parameters, packed.plant_state, packed.controller_parameters, cs, packed.noise(), 0, n,
             *records.loop_arguments(keep_weights))
    records.mark_diverged()
    return _trajectories(records, packed.controller_types, packed.sample_time, cs, packed.nn_size, keep_weights)


def _trajectories(records: Records, controller_types: list[str], sample_time: float, cs: np.ndarray, nn_size: int,
                  keep_weights: bool, commands: np.ndarray | None = None) -> BatchTrajectory:
    return BatchTrajectory(**series_fields(records, sample_time), controller_type=controller_types,
                           sample_time=sample_time, final_weights=cs[:, ck.X_W:ck.X_W + nn_size].copy(),
                           weights=records.weights if keep_weights else None, diverged_at=records.diverged_at,
                           commands=commands)
