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
from dataclasses import dataclass

import numpy as np

from hdd_common.jit import set_threads
from hdd_controller_pkg import kernels as ck
from hdd_plant_pkg.benchmark.parameter_sets import SAMPLE_TIME
from hdd_tools.engine.benchmark_runs import is_benchmark, run_benchmark_batch
from hdd_tools.engine.loop import run_loop
from hdd_tools.engine.packing import RunValues, pack_runs
from hdd_tools.engine.records import Records
from hdd_tools.engine.simulator import CONTROL_SERIES, PLANT_SERIES, Trajectory


@dataclass(slots=True)
class BatchTrajectory:
    """N runs, n samples: every series has shape (N, n) (row i = run i, like Trajectory of run i); views of the
    records (runs, n, fields)."""

    controller_type: list[str]
    sample_time: float
    t: np.ndarray  # (n,)
    y: np.ndarray
    q: np.ndarray
    q_dot: np.ndarray
    z: np.ndarray
    friction: np.ndarray
    w_in: np.ndarray
    w_out: np.ndarray
    noise: np.ndarray
    u: np.ndarray
    u_raw: np.ndarray
    qd: np.ndarray
    e1: np.ndarray
    e2: np.ndarray
    mu: np.ndarray
    nn_output: np.ndarray
    weight_norm: np.ndarray
    saturated: np.ndarray
    final_weights: np.ndarray  # (N, L+1): W_n after the last sample (zeros for runs without the NN)
    weights: np.ndarray | None  # (N, n, L+1) W_k per sample when keep_weights=True
    diverged_at: np.ndarray  # (N,) first sample whose y is not finite (a single run raises there), -1 if none
    commands: np.ndarray | None = None  # (N, n, m) hdd_benchmark runs: the command of each plant input per sample

    @property
    def num_runs(self) -> int:
        return self.y.shape[0]

    def row(self, i: int) -> Trajectory:
        """Run i as a Trajectory (views of the batch's arrays; weights only with keep_weights)."""
        series = {name: getattr(self, name)[i] for name in (*PLANT_SERIES[1:], *CONTROL_SERIES)}
        weights = self.weights[i] if self.weights is not None else np.zeros((self.t.size, 0))
        if self.weights is not None and self.controller_type[i] != "rise_nn" and self.commands is not None:
            weights = np.zeros((self.t.size, 0))  # as simulate() reports a run without the NN
        return Trajectory(self.controller_type[i], self.sample_time, self.t, **series, weights=weights,
                          saturated=self.saturated[i],
                          commands=None if self.commands is None else self.commands[i])


def simulate_batch(runs: Sequence[RunValues], num_samples: int | None = None,
                   keep_weights: bool = False, workers: int = 1) -> BatchTrajectory:
    """Run every (plant_values, controller_values) of ``runs`` for ``num_samples`` (default: the runs' common
    plant num_samples) and return all trajectories; row i equals ``simulate(*runs[i], num_samples)`` (a diverged
    run's row is NaN from its ``diverged_at`` sample on, where simulate raises).

    ``workers``: threads that take the runs in parallel; it changes no value."""
    if int(workers) < 1:
        raise ValueError(f"workers must be >= 1, got {workers}")
    if runs and is_benchmark(runs[0][0]):
        result = run_benchmark_batch(runs, num_samples, keep_weights, int(workers))
        return _trajectories(result.records, result.controller_types, SAMPLE_TIME, result.controller_state,
                             result.nn_size, keep_weights, result.commands)
    packed = pack_runs(runs, num_samples)
    N, n = packed.num_runs, packed.num_samples
    records = Records.allocate(N, n, packed.nn_size, keep_weights)
    set_threads(int(workers))
    cs = packed.controller_state
    run_loop(packed.plant_parameters, packed.plant_state, packed.controller_parameters, cs, packed.noise(), 0, n,
             *records.loop_arguments(keep_weights))
    records.mark_diverged()
    return _trajectories(records, packed.controller_types, packed.sample_time, cs, packed.nn_size, keep_weights)


def _trajectories(records: Records, controller_types: list[str], sample_time: float, cs: np.ndarray, nn_size: int,
                  keep_weights: bool, commands: np.ndarray | None = None) -> BatchTrajectory:
    p, c = records.plant_series, records.control_series
    n = records.meas.shape[1]
    final_w = cs[:, ck.X_W:ck.X_W + nn_size].copy()
    return BatchTrajectory(
        controller_types, sample_time, np.arange(n) * sample_time, p("y"), p("q"), p("q_dot"),
        p("z"), p("friction"), p("w_in"), p("w_out"), p("noise"), c("u"), c("u_raw"), c("qd"), c("e1"), c("e2"),
        c("mu"), c("nn_output"), c("weight_norm"), c("saturated") != 0.0, final_w,
        records.weights if keep_weights else None, records.diverged_at, commands)
