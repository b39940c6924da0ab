"""The lock-step loop of many runs, compiled: the plant and controller kernels called in the nodes' order.

for each block of runs (in parallel): for k in [k0, k1): measure y_k; u_k = control(y_k); advance(u_k), each a loop
over the block's runs. Every run's arithmetic is the one the nodes run per sample (the same kernel functions), so a
batch column equals the run alone, and the in-process simulator (a batch of one) equals the node graph, bit for bit.
"""
from __future__ import annotations

import math

from hdd_common.jit import jit, jit_parallel, prange
from hdd_controller_pkg.kernels import (C_LAW, LAW_BENCHMARK_BASELINE, O_U, baseline_update, control_update,
                                        control_update_rows)
from hdd_plant_pkg.benchmark.kernels import benchmark_advance_batch, benchmark_measure_batch
from hdd_plant_pkg.kernels import M_Y, plant_advance_batch, plant_measure_batch

# Runs stepped together by one thread: their RK4 stage loops overlap independent chains in the CPU. Few enough that
# a sample's records of the block (each run's on its own page: records are (runs, n, fields)) stay in the TLB and
# the block's parameter and state columns in L1 (best of 512, 64, 32, 16, 8 by CPU time per sample: 16, ~20 % less
# than 512 for PD, ~30 % for RISE-NN).
RUN_BLOCK = 16
BLOCK = 512  # run_benchmark_loop's blocks (the HDD benchmark plant's loop, not measured at other sizes)


@jit
def measured_finite(meas, diverged_at, i: int, k: int) -> bool:  # type: ignore[no-untyped-def]
    """Whether run i's y_k is finite; if not, the run diverged at k (a single run raises there)."""
    if math.isfinite(meas[i, k, M_Y]):
        return True
    diverged_at[i] = k
    return False


@jit_parallel
def run_loop(pp, ps, cp, cs, noise, k0: int, k1: int, meas, ctrl, weights, keep_weights: bool,  # type: ignore[no-untyped-def]
             diverged_at, work, u) -> None:
    """Samples [k0, k1) of every run. pp (P, N), ps (S, N): the plant parameters and states (columns = runs); cp
    (N, C), cs (N, X): the controllers' (rows = runs); changed in place. noise: (N, >= k1); meas (N, n, 10), ctrl
    (N, n, 13): the records, indexed by k; weights: (N, n, L+1) with keep_weights, else (N, 1, L+1) holding the
    latest W_k; work (PLANT_WORK, N) and u (N,): scratch. A run whose measurement is not finite stops there (a
    single run raises at that sample): diverged_at[i] = k, its later records are left as they were, and its
    plant is held (command 0) while the others go on."""
    n_runs = ps.shape[1]
    for b in prange((n_runs + RUN_BLOCK - 1) // RUN_BLOCK):
        lo = b * RUN_BLOCK
        hi = min(n_runs, lo + RUN_BLOCK)
        for k in range(k0, k1):
            plant_measure_batch(pp, ps, noise, meas, k, lo, hi)
            for i in range(lo, hi):
                # measured_finite without its call: per run and sample, an array argument costs an atomic
                # reference count on an array both threads share.
                if diverged_at[i] < 0 and not math.isfinite(meas[i, k, M_Y]):
                    diverged_at[i] = k
            control_update_rows(cp, cs, float(k), meas[:, k, M_Y], ctrl[:, k], weights[:, k if keep_weights else 0],
                                lo, hi, diverged_at)
            for i in range(lo, hi):
                u[i] = ctrl[i, k, O_U] if diverged_at[i] < 0 else 0.0
            plant_advance_batch(pp, ps, u, work, lo, hi)


@jit_parallel
def run_benchmark_loop(plant_measure, plant_advance, cp, cs, k0: int, k1: int, meas, ctrl, weights,  # type: ignore[no-untyped-def]
                       keep_weights: bool, diverged_at, u, commands, baseline, baseline_state,
                       position_unit: float, record_offset: int, block: int) -> None:
    """Samples [k0, k1) of every run on the HDD benchmark plant, in the same order as run_loop (measure, control,
    advance). plant_measure / plant_advance: the arrays of hdd_plant_pkg.benchmark.plant.BenchmarkBatch
    (measure_arguments(), advance_arguments()); u (N, m): the commands of a sample, one per plant input (a
    single-rate law's u repeated; the benchmark baseline's own m commands), kept in commands (N, n, m).
    baseline = its (A, B, C, D), baseline_state = (x (N, nb), x_next (N, nb), error (N, 1)); position_unit: the
    track pitch [m] (the baseline's error is in tracks). Sample k is recorded at index k - record_offset of meas,
    ctrl, weights (with keep_weights) and commands: a caller may step a long run through a short window of records
    (the disturbances stay indexed by k). block: runs per thread's block (any value gives the same bits: runs are
    independent; a batch smaller than run_loop's BLOCK still spreads over the threads)."""
    Cy, Dy, x, zero_u, output, force, held, y2 = plant_measure
    (A, B, x_a, x_next), (force_a, plant_input, held_a) = plant_advance
    bA, bB, bC, bD = baseline
    bx, bx_next, berror = baseline_state
    n_runs = x.shape[0]
    m = u.shape[1]
    for b in prange((n_runs + block - 1) // block):
        lo = b * block
        hi = min(n_runs, lo + block)
        for k in range(k0, k1):
            r = k - record_offset
            benchmark_measure_batch(Cy, Dy, x, zero_u, output, force, held, y2, meas, k, r, lo, hi)
            for i in range(lo, hi):
                for j in range(m):
                    u[i, j] = 0.0
                if diverged_at[i] >= 0:
                    continue
                if not math.isfinite(meas[i, r, M_Y]):  # measured_finite, with the record index r of sample k
                    diverged_at[i] = k
                    continue
                y = meas[i, r, M_Y]
                if int(cp[i, C_LAW]) == LAW_BENCHMARK_BASELINE:
                    baseline_update(cp[i], cs[i], float(k), y, ctrl[i, r], bA, bB, bC, bD, bx[i], bx_next[i],
                                    berror[i], u[i], position_unit)
                else:
                    control_update(cp[i], cs[i], float(k), y, ctrl[i, r], weights[i, r if keep_weights else 0])
                    for j in range(m):
                        u[i, j] = ctrl[i, r, O_U]
                for j in range(m):
                    commands[i, r, j] = u[i, j]
            benchmark_advance_batch(A, B, x_a, x_next, u, force_a, plant_input, held_a, k, lo, hi)
