"""The lock-step loop of many runs on the HDD benchmark plant, compiled: the plant and controller kernels called in
the nodes' order (measure, control, advance), as hdd_tools.engine.loop.run_loop for the LuGre plant.

The runs are stepped in blocks, each block's runs side by side as the kernels' lanes (structure of arrays: a
state is (states, lanes)), so every loop over the lanes is the inner, vectorised one, and a block's states and
matrix entries stay in L1. The arithmetic of a lane is the kernels' for one run: the node (one lane) and a batch
column give the same bits.
"""
from __future__ import annotations

import math

import numpy as np

from hdd_common.jit import jit_inline, jit_parallel, prange
from hdd_controller_pkg.kernels import (C_LAW, LAW_BENCHMARK_BASELINE, LAW_STATE_SPACE, O_QD, O_U,
                                        baseline_update_lanes, control_update_rows, state_space_update_row)
from hdd_plant_pkg.benchmark.kernels import benchmark_advance_lanes, benchmark_measure_lanes
from hdd_plant_pkg.kernels import M_Y
from hdd_tools.engine.pes_sums import accumulate_pes

MAX_LANES = 64
"""Most runs of one block: a block's states (15 + 10 of a lane), the plant's 95 nonzero matrix entries per lane and
the records' rows stay in L1 up to about this many."""


LANE_MULTIPLE = 16
"""Lanes a block is padded to a multiple of (padded_blocks): LLVM's vectorised loop over the lanes takes 16 doubles an
iteration (4 AVX2 vectors, interleaved), so a block of 15 or 30 lanes would step its last 15 or 14 in scalar code."""


def lanes_for(runs: int, threads: int) -> int:
    """Runs per block: one block per thread, at most MAX_LANES (the bits do not depend on it)."""
    return max(1, min(MAX_LANES, -(-runs // max(1, threads))))


def padded_blocks(runs: int, threads: int) -> tuple[int, int]:
    """(runs, lanes): a batch of ``runs`` padded to blocks of a multiple of LANE_MULTIPLE lanes each, at most
    MAX_LANES, one block per thread while there are LANE_MULTIPLE runs for each; fewer than LANE_MULTIPLE runs are
    not padded (lanes_for's blocks)."""
    if runs < LANE_MULTIPLE:
        return runs, lanes_for(runs, threads)
    blocks = max(1, min(threads, -(-runs // LANE_MULTIPLE)), -(-runs // MAX_LANES))
    lanes = LANE_MULTIPLE * -(-runs // (blocks * LANE_MULTIPLE))
    return lanes * -(-runs // lanes), lanes


@jit_parallel
def run_benchmark_loop(plant_measure, plant_advance, cp, cs, k0: int, k1: int, meas, ctrl, weights,
                       keep_weights: bool, full: bool, diverged_at, u, commands, baseline, baseline_state,
                       position_unit: float, state_space, state_space_state, record_offset: int,
                       lanes: int) -> None:
    """Samples [k0, k1) of every run on the HDD benchmark plant, in the same order as run_loop (measure, control,
    advance). plant_measure / plant_advance: the arrays of hdd_plant_pkg.benchmark.plant.BenchmarkBatch
    (measure_arguments(), advance_arguments()); u (N, m): scratch of the state_space law. baseline = its (A, B, C,
    D), baseline_state = (x (N, nb), x_next (N, nb), error (N, 1)); position_unit: the track pitch [m] (the
    baseline's error is in tracks). state_space = the state_space law's matrices per run (A (N, ns, ns), B (N, ns,
    1), C (N, m, ns), D (N, m, 1), bumpless gain (N, ns, m); zero-padded to the batch's largest ns, which leaves
    every sum's value unchanged), state_space_state = (x, x_next (N, ns), error (N, 1), input unit (N,)).
    Sample k is recorded at index k - record_offset of meas, ctrl, weights (with keep_weights) and commands (N,
    ., m: the commands of a sample, one per plant input; a single-rate law's u repeated): every field with
    ``full``, else y (meas) and qd (ctrl) only (the other laws' ctrl rows in full), so a caller may step a long
    run through a short window of records (the disturbances stay indexed by k). A run whose y is not finite
    stops there: diverged_at[i] = k, its controller is left alone and its plant held (commands 0). lanes: runs per
    block (lanes_for; any value gives the same bits: runs are independent)."""
    # Flat tuples only into the parallel loop's body (numba passes no nested tuple to its threads).
    Cy, x, disturbances, held, _ = plant_measure
    (A, B, _, _), _ = plant_advance
    bA, bB, bC, bD = baseline
    bx = baseline_state[0]
    sA, sB, sC, sD, sG = state_space
    sx, sx_next, serror, sunit = state_space_state
    n_runs, m = x.shape[0], commands.shape[2]
    for b in prange((n_runs + lanes - 1) // lanes):
        g0 = b * lanes
        w = min(n_runs, g0 + lanes) - g0
        block = block_arrays(Cy, A, B, x, bx, cp, m, g0, w)
        block_samples(disturbances, held, block, cp, cs, g0, w, k0, k1, meas, ctrl, weights, keep_weights, full,
                      diverged_at, u, commands, (bA, bB, bC, bD), position_unit, (sA, sB, sC, sD, sG),
                      (sx, sx_next, serror, sunit), record_offset)
        block_store(block, x, bx, g0, w)


@jit_parallel
def run_benchmark_windows(plant_measure, plant_advance, cp, cs, n: int, window: int, meas, ctrl, weights,
                          diverged_at, u, commands, baseline, baseline_state, position_unit: float, state_space,
                          state_space_state, lanes: int, series, pes, sums) -> None:
    """Samples [0, n) of every run, as run_benchmark_loop without ``full`` (the same block_samples), each block
    stepped through windows of ``window`` samples of records (meas, ctrl, weights, commands: (N, >= window, .)),
    reused; after each window its y and qd go to ``series`` = (y, qd) (N, n) when those are not empty ((0, 0)),
    and to the PES sums ``sums`` (engine.pes_sums.PesSums' sector_sum, shift, shifted_sum, shifted_square, tail,
    extremes, finite) with pes = (skip, sectors, revolutions, pitch, scale) when sector_sum is not empty
    (engine.pes_sums.accumulate_pes). One call for the whole run: the block's set-up is made once, and a thread
    keeps its block from the first sample to the last."""
    Cy, x, disturbances, held, _ = plant_measure
    (A, B, _, _), _ = plant_advance
    bA, bB, bC, bD = baseline
    bx = baseline_state[0]
    sA, sB, sC, sD, sG = state_space
    sx, sx_next, serror, sunit = state_space_state
    y_out, qd_out = series
    skip, sectors, revolutions, pitch, scale = pes
    sector_sum, shift, shifted_sum, shifted_square, tail, extremes, finite = sums
    n_runs, m = x.shape[0], commands.shape[2]
    keep_series = y_out.shape[0] > 0
    keep_sums = sector_sum.shape[0] > 0
    for b in prange((n_runs + lanes - 1) // lanes):
        g0 = b * lanes
        w = min(n_runs, g0 + lanes) - g0
        g1 = g0 + w
        block = block_arrays(Cy, A, B, x, bx, cp, m, g0, w)
        for k0 in range(0, n, window):
            k1 = min(n, k0 + window)
            block_samples(disturbances, held, block, cp, cs, g0, w, k0, k1, meas, ctrl, weights, False, False,
                          diverged_at, u, commands, (bA, bB, bC, bD), position_unit, (sA, sB, sC, sD, sG),
                          (sx, sx_next, serror, sunit), k0)
            if keep_series:
                for i in range(g0, g1):
                    for k in range(k0, k1):
                        y_out[i, k] = meas[i, k - k0, M_Y]
                        qd_out[i, k] = ctrl[i, k - k0, O_QD]
            if keep_sums:
                accumulate_pes(meas[g0:g1], ctrl[g0:g1], M_Y, O_QD, k0, k1, skip, sectors, revolutions, pitch,
                               scale, sector_sum[g0:g1], shift[g0:g1], shifted_sum[g0:g1], shifted_square[g0:g1],
                               tail[g0:g1], extremes[g0:g1], finite[g0:g1])
        block_store(block, x, bx, g0, w)


@jit_inline
def block_arrays(Cy, A, B, x, bx, cp, m: int, g0: int, w: int):
    """The block of runs [g0, g0 + w) as lanes: its states (states, lanes) from the batch's rows, scratch, its
    matrix values (entries, lanes) as arrays of their own (the kernels index them by lane), and whether every run
    of it has the benchmark baseline (Cy, A, B: the plant's sparse matrices, x (N, nx) and bx (N, nb) the plant's
    and the baseline's states). Made once per call, not per sample."""
    nx, nb = x.shape[1], bx.shape[1]
    xs, xs_next = np.empty((nx, w)), np.empty((nx, w))
    bxs, bxs_next = np.empty((nb, w)), np.empty((nb, w))
    us, plant_input, y2 = np.empty((m, w)), np.empty((m, w)), np.empty((2, w))
    ys, error = np.empty(w), np.empty((1, w))
    cy_b = (Cy[0], Cy[1], np.ascontiguousarray(Cy[2][:, g0:g0 + w]))
    a_b = (A[0], A[1], np.ascontiguousarray(A[2][:, g0:g0 + w]))
    b_b = (B[0], B[1], np.ascontiguousarray(B[2][:, g0:g0 + w]))
    for i in range(w):
        for s in range(nx):
            xs[s, i] = x[g0 + i, s]
        for s in range(nb):
            bxs[s, i] = bx[g0 + i, s]
    every_baseline = True
    for i in range(w):
        if int(cp[g0 + i, C_LAW]) != LAW_BENCHMARK_BASELINE:
            every_baseline = False
    return cy_b, a_b, b_b, xs, xs_next, bxs, bxs_next, us, plant_input, y2, ys, error, every_baseline


@jit_inline
def block_store(block, x, bx, g0: int, w: int) -> None:
    """The block's states back into the batch's rows x (N, nx) and bx (N, nb)."""
    xs, bxs = block[3], block[5]
    for i in range(w):
        for s in range(xs.shape[0]):
            x[g0 + i, s] = xs[s, i]
        for s in range(bxs.shape[0]):
            bx[g0 + i, s] = bxs[s, i]


@jit_inline
def block_samples(disturbances, held, block, cp, cs, g0: int, w: int, k0: int, k1: int, meas, ctrl, weights,
                  keep_weights: bool, full: bool, diverged_at, u, commands, baseline, position_unit: float,
                  state_space, state_space_state, record_offset: int) -> None:
    """Samples [k0, k1) of the block of runs [g0, g0 + w) (block_arrays), as run_benchmark_loop describes."""
    cy_b, a_b, b_b, xs, xs_next, bxs, bxs_next, us, plant_input, y2, ys, error, every_baseline = block
    bA, bB, bC, bD = baseline
    sA, sB, sC, sD, sG = state_space
    sx, sx_next, serror, sunit = state_space_state
    m = us.shape[0]
    for k in range(k0, k1):
        r = k - record_offset
        benchmark_measure_lanes(cy_b, xs, disturbances, held, y2, meas, g0, k, r, 0, w, full)
        running = True
        for i in range(w):
            g = g0 + i
            ys[i] = meas[g, r, M_Y]
            if diverged_at[g] < 0 and not math.isfinite(ys[i]):
                diverged_at[g] = k
            if diverged_at[g] >= 0:
                running = False
        if every_baseline and running:
            baseline_update_lanes(cp, cs, g0, 0, w, float(k), ys, ctrl, r, full, bA, bB, bC, bD, bxs, bxs_next,
                                  error, us, position_unit)
        else:
            for i in range(w):
                g = g0 + i
                for j in range(m):
                    us[j, i] = 0.0
                if diverged_at[g] >= 0:
                    continue
                law = int(cp[g, C_LAW])
                if law == LAW_BENCHMARK_BASELINE:
                    baseline_update_lanes(cp, cs, g0, i, i + 1, float(k), ys, ctrl, r, full, bA, bB, bC, bD,
                                          bxs, bxs_next, error, us, position_unit)
                elif law == LAW_STATE_SPACE:
                    state_space_update_row(cp, cs, g, float(k), meas[:, r, M_Y], ctrl, r, full, sA, sB, sC, sD,
                                           sG, sx, sx_next, serror, u, sunit[g])
                    for j in range(m):
                        us[j, i] = u[g, j]
                else:
                    control_update_rows(cp, cs, float(k), meas[:, r, M_Y], ctrl[:, r],
                                        weights[:, r if keep_weights else 0], g, g + 1, diverged_at)
                    for j in range(m):
                        us[j, i] = ctrl[g, r, O_U]
        if full:
            for i in range(w):
                if diverged_at[g0 + i] < 0:
                    for j in range(m):
                        commands[g0 + i, r, j] = us[j, i]
        benchmark_advance_lanes(a_b, b_b, xs, xs_next, us, disturbances, plant_input, held, g0, k, 0, w)
