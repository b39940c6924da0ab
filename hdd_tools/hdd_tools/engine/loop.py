"""The lock-step loop of many runs, compiled: the plant and controller kernels called in the nodes' order.

for each block of runs (in parallel): for k in [k0, k1): measure y_k; u_k = control(y_k); advance(u_k), each a loop
over the block's runs. Every run's arithmetic is the one the nodes run per sample (the same kernel functions), so a
batch column equals the run alone, and the in-process simulator (a batch of one) equals the node graph, bit for bit.
"""
from __future__ import annotations

import math

import numpy as np

from hdd_common.jit import jit, jit_parallel, prange
from hdd_controller_pkg.kernels import C_LAW, LAW_RISE_NN, O_U, OUTPUT_FIELDS, control_update_rows_scratch
from hdd_controller_pkg.nn import NN_SCRATCH
from hdd_plant_pkg.kernels import M_Y, MEASUREMENT_FIELDS, PLANT_WORK, plant_advance_batch, plant_measure_batch

MEASUREMENT_ROW = len(MEASUREMENT_FIELDS)
OUTPUT_ROW = len(OUTPUT_FIELDS)

# Runs stepped together by one thread. The plant's RK4 loops over a block's runs are vectorised (several runs per
# instruction) and the CPU overlaps consecutive iterations, so a block needs enough runs to fill both, and few
# enough that its parameter and state columns and scratch stay in L1. The loop's CPU per sample, PD, 4096 runs,
# 1 thread: 32 runs 165 ns, 64 runs 149, 128 runs 145, 256 runs 142 (RISE-NN 217, 209, 199, 193); 64 still
# spreads a batch of 128 runs over two threads.
RUN_BLOCK = 64


@jit
def measured_finite(meas, diverged_at, i: int, k: int) -> bool:
    """Whether run i's y_k is finite; if not, the run diverged at k (a single run raises there)."""
    if math.isfinite(meas[i, k, M_Y]):
        return True
    diverged_at[i] = k
    return False


@jit
def column_major_copy(rows):
    """A column-major copy of the (m, c) array ``rows``: (m, c) with the m values of a column side by side (a copy
    even when rows is already so, as one row is)."""
    columns = np.empty((rows.shape[1], rows.shape[0]))
    for i in range(rows.shape[0]):
        for j in range(rows.shape[1]):
            columns[j, i] = rows[i, j]
    return columns.T


@jit_parallel
def run_loop(pp, ps, cp, cs, noise, k0: int, k1: int, meas, ctrl, weights, keep_weights: bool,
             diverged_at, selected, columns, record_offset: int = 0) -> None:
    """Samples [k0, k1) of every run. pp (P, N), ps (S, N): the plant parameters and states (columns = runs); cp
    (N, C), cs (N, X): the controllers' (rows = runs); changed in place. noise: (N, >= k1). The records, indexed
    by k: with an empty ``columns``, meas (N, n, 10) and ctrl (N, n, 13), every field; else only the fields
    ``columns`` names (indices into a measurement row followed by a controller row, 10 + O_*), selected[f, i, k]
    = field columns[f] of run i (meas and ctrl unused). weights: (N, n, L+1) with keep_weights, else (N, 1, L+1)
    holding the latest W_k. A run whose measurement is not finite stops there (a single run raises at that
    sample): diverged_at[i] = k, its later records are left as they were, and its plant is held (command 0)
    while the others go on. record_offset: sample k is recorded at index k - record_offset (records of the window
    [k0, k1) alone, as analysis.online_scores steps a batch; weights with keep_weights stay indexed by k)."""
    n_runs = ps.shape[1]
    every_field = columns.shape[0] == 0
    for b in prange((n_runs + RUN_BLOCK - 1) // RUN_BLOCK):
        lo = b * RUN_BLOCK
        hi = min(n_runs, lo + RUN_BLOCK)
        m = hi - lo
        # The block's plant columns in arrays of their own, (P, m) and (S, m): in the batch's (P, N) arrays the
        # rows are N * 8 bytes apart, for a power-of-two N a multiple of 4 KiB, so the rows a stage reads would
        # share L1 sets and stall on false store-to-load aliasing.
        bpp = np.ascontiguousarray(pp[:, lo:hi])
        bps = np.ascontiguousarray(ps[:, lo:hi])
        work = np.empty((PLANT_WORK, m))
        u = np.empty(m)
        # The block's controller rows and divergence copied, the other arrays viewed, once; the kernels write
        # the sample's rows into the block's own (m, 1, 10) and (m, 13), which the loop copies into the records.
        # Each kernel call takes a reference to its array arguments: an atomic count that, on an array both
        # threads share, moves between the cores.
        # The controller rows go in column-major (m, C) and (m, X) arrays: the runs side by side, so the loops
        # over runs (the NN weights' step) read and write consecutive values.
        bcp, bcs = column_major_copy(cp[lo:hi]), column_major_copy(cs[lo:hi])
        bdiverged = diverged_at[lo:hi].copy()
        bnoise, bweights = noise[lo:hi], weights[lo:hi]
        w_k = column_major_copy(weights[lo:hi, 0])
        row_meas = np.empty((m, 1, MEASUREMENT_ROW))
        row_ctrl = np.empty((m, OUTPUT_ROW))
        # Views and scratch made once, not per sample (a view costs an atomic reference count, an allocation more:
        # for a block of one run, as many as the sample's arithmetic).
        row_y = row_meas[:, 0, M_Y]
        noise_k = np.empty((m, 1))
        scratch = np.empty((NN_SCRATCH, m))
        nn_size = w_k.shape[1]
        # Only a RISE-NN run writes its row of w_k. In a block without one, w_k keeps its first values, and when
        # those are all +0.0 (a run's start) the records they would be copied into already hold them (the weights'
        # records start as zeros): the copy is skipped, which changes no bit.
        weights_move = False
        for i in range(m):
            weights_move = weights_move or int(bcp[i, C_LAW]) == LAW_RISE_NN
            for j in range(nn_size):
                weights_move = weights_move or w_k[i, j] != 0.0 or math.copysign(1.0, w_k[i, j]) < 0.0
        for k in range(k0, k1):
            for i in range(m):
                noise_k[i, 0] = bnoise[i, k]
            plant_measure_batch(bpp, bps, noise_k, row_meas, 0, 0, m)
            for i in range(m):
                # measured_finite without its call: per run and sample, an array argument costs an atomic
                # reference count.
                if bdiverged[i] < 0 and not math.isfinite(row_meas[i, 0, M_Y]):
                    bdiverged[i] = k
            control_update_rows_scratch(bcp, bcs, float(k), row_y, row_ctrl, w_k, 0, m, bdiverged, scratch)
            if keep_weights and weights_move:
                for i in range(m):
                    for j in range(nn_size):
                        bweights[i, k, j] = w_k[i, j]
            for i in range(m):
                u[i] = row_ctrl[i, O_U] if bdiverged[i] < 0 else 0.0
            if every_field:
                for i in range(m):
                    for c in range(MEASUREMENT_ROW):
                        meas[lo + i, k - record_offset, c] = row_meas[i, 0, c]
                    for c in range(OUTPUT_ROW):
                        ctrl[lo + i, k - record_offset, c] = row_ctrl[i, c]
            else:
                for f in range(columns.shape[0]):
                    c = columns[f]
                    if c < MEASUREMENT_ROW:
                        for i in range(m):
                            selected[f, lo + i, k - record_offset] = row_meas[i, 0, c]
                    else:
                        for i in range(m):
                            selected[f, lo + i, k - record_offset] = row_ctrl[i, c - MEASUREMENT_ROW]
            plant_advance_batch(bpp, bps, u, work, 0, m)
        ps[:, lo:hi] = bps
        cs[lo:hi] = bcs
        diverged_at[lo:hi] = bdiverged
        if not keep_weights:
            bweights[:, 0] = w_k

