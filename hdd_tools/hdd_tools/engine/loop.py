"""The lock-step loop of many runs, compiled: the plant and controller kernels called in the nodes' order.

for each block of runs (in parallel): for k in [k0, k1): measure y_k; u_k = control(y_k); advance(u_k), each a loop
over the block's runs. Every run's arithmetic is the one the nodes run per sample (the same kernel functions), so a
batch column equals the run alone, and the in-process simulator (a batch of one) equals the node graph, bit for bit.
"""
from __future__ import annotations

import math

import numpy as np

from hdd_common.jit import jit, jit_parallel, prange
from hdd_controller_pkg.kernels import O_U, control_update_rows
from hdd_plant_pkg.kernels import M_Y, PLANT_WORK, plant_advance_batch, plant_measure_batch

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


@jit_parallel
def run_loop(pp, ps, cp, cs, noise, k0: int, k1: int, meas, ctrl, weights, keep_weights: bool,
             diverged_at) -> None:
    """Samples [k0, k1) of every run. pp (P, N), ps (S, N): the plant parameters and states (columns = runs); cp
    (N, C), cs (N, X): the controllers' (rows = runs); changed in place. noise: (N, >= k1); meas (N, n, 10), ctrl
    (N, n, 13): the records, indexed by k; weights: (N, n, L+1) with keep_weights, else (N, 1, L+1) holding the
    latest W_k. A run whose measurement is not finite stops there (a single run raises at that sample):
    diverged_at[i] = k, its later records are left as they were, and its plant is held (command 0) while the
    others go on."""
    n_runs = ps.shape[1]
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
        # Views of the block's rows, made once: a view per sample costs an atomic reference count on an array
        # the threads share.
        bcp, bcs, bnoise, bmeas, bctrl = cp[lo:hi], cs[lo:hi], noise[lo:hi], meas[lo:hi], ctrl[lo:hi]
        bweights, bdiverged = weights[lo:hi], diverged_at[lo:hi]
        for k in range(k0, k1):
            plant_measure_batch(bpp, bps, bnoise, bmeas, k, 0, m)
            for i in range(m):
                # measured_finite without its call: per run and sample, an array argument costs an atomic
                # reference count on an array both threads share.
                if bdiverged[i] < 0 and not math.isfinite(bmeas[i, k, M_Y]):
                    bdiverged[i] = k
            control_update_rows(bcp, bcs, float(k), bmeas[:, k, M_Y], bctrl[:, k],
                                bweights[:, k if keep_weights else 0], 0, m, bdiverged)
            for i in range(m):
                u[i] = bctrl[i, k, O_U] if bdiverged[i] < 0 else 0.0
            plant_advance_batch(bpp, bps, u, work, 0, m)
        ps[:, lo:hi] = bps
