"""The benchmark plant's per-sample kernels: a discrete LTI plant per run, its matrices' nonzero entries only.

A batch of N runs is a set of arrays with one leading row per run (``BenchmarkBatch``): the plant matrices A (N, nx,
nx), B (N, nx, m), the read-out Cy (N, 2, nx) = (the plant's C; the velocity's), the state x (N, nx) and the
disturbance sequences precomputed from the seeds (hdd_plant_pkg.benchmark.run.benchmark_disturbances), one set per
distinct set of disturbance parameters, shared by the runs that have it (``source``).
The kernels step ``lanes``: runs side by side in structure-of-arrays form (a state is (nx, lanes), lane i is run
g0 + i), so the loop over the lanes is the inner, vectorised one. The engine steps blocks of runs as lanes; a
single run (the plant node, the in-process simulator) is the batch's x.T, one lane per run.
The order of one sample is the reference loop's (hdd_tools.analysis.benchmark_reference.closed_loop_into):

    measure:  pes = C x + d_out[k]                [track];  y = pes * track pitch   [m]
    control:  m commands u (a single-rate controller repeats its u into every input)
    advance:  x <- A x + B (u + force[k])

The modal plant's matrices are mostly structural zeros (the 15-state plant's A has 66 nonzero entries of 225): a
matrix enters the kernels as ``sparse_entries``, its entries nonzero in some run of the batch, in row order. Each
row's sum is the dense sum left to right with the zero entries' terms left out, started from +0.0: a sum started
from +0.0 is never -0.0 in round-to-nearest, so adding a term 0 * x = +-0 of a finite x leaves it unchanged, and
the sums are the dense ones bit for bit while the state is finite. (A dense sum turns a state that overflowed into
NaN in every row at once, through 0 * inf; here the overflow travels along the plant's couplings, so a diverging
run's non-finite y may come a few samples later.)
"""
from __future__ import annotations

import numpy as np

from hdd_common.jit import jit_inline
from hdd_plant_pkg.benchmark.parameter_sets import SAMPLE_TIME, TRACK_PITCH
from hdd_plant_pkg.kernels import M_FRICTION, M_NOISE, M_Q, M_T, M_U_APPLIED, M_V, M_W_IN, M_W_OUT, M_Y, M_Z


def sparse_entries(matrices: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(rows, cols, values (count, N)) of the entries of N stacked (N, r, c) matrices that are nonzero in some
    run, in row order (the kernels' form of a matrix per run)."""
    pattern = np.any(matrices != 0.0, axis=0)
    rows, cols = np.nonzero(pattern)  # row order, columns ascending in a row
    return (rows.astype(np.int64), cols.astype(np.int64),
            np.ascontiguousarray(matrices[:, rows, cols].T, dtype=np.float64))


@jit_inline
def sparse_rows_into(matrix, src, dst, lo: int, hi: int, entries: int) -> None:
    """dst[r, i] += M[r, c] src[c, i] for the first ``entries`` of the sparse matrix (rows, cols, values (count,
    lanes)) and lanes [lo, hi), entry by entry in row order (each row's terms in column order)."""
    rows, cols, values = matrix
    for e in range(entries):
        r = rows[e]
        c = cols[e]
        for i in range(lo, hi):
            dst[r, i] += values[e, i] * src[c, i]


@jit_inline
def benchmark_output_lanes(Cy, x, y2, lo: int, hi: int, velocity: bool) -> None:
    """y2[0, i] = C x (position [track]) and, with ``velocity``, y2[1, i] = Cv x [track/s] for lanes [lo, hi)."""
    rows = Cy[0]
    count = rows.shape[0]
    for r in range(2):
        for i in range(lo, hi):
            y2[r, i] = 0.0
    if not velocity:
        while count > 0 and rows[count - 1] > 0:  # the position row's entries come first
            count -= 1
    sparse_rows_into(Cy, x, y2, lo, hi, count)


@jit_inline
def benchmark_record_row(meas, g: int, d: int, record: int, k: int, position: float, velocity: float, output,
                         force, held) -> None:
    """Run g's measurement row meas[g, record] at sample k (layout hdd_plant_pkg.kernels.M_*), in metres:
    y = (C x + output[k, 0]) * track pitch, q = C x * track pitch, q' = Cv x * track pitch, w_in = force[k, 0] [A],
    w_out = output[k, 0] (every output disturbance) and noise = output[k, 1] (its sensor-noise part) in metres,
    u_applied = the first command held over the last sample; z = friction = 0 (no friction in this plant); d: the
    run's row of output and force."""
    meas[g, record, M_T] = float(k) * SAMPLE_TIME
    meas[g, record, M_Y] = (position + output[d, k, 0]) * TRACK_PITCH
    meas[g, record, M_Q] = position * TRACK_PITCH
    meas[g, record, M_V] = velocity * TRACK_PITCH
    meas[g, record, M_Z] = 0.0
    meas[g, record, M_FRICTION] = 0.0
    meas[g, record, M_W_IN] = force[d, k, 0]
    meas[g, record, M_W_OUT] = output[d, k, 0] * TRACK_PITCH
    meas[g, record, M_NOISE] = output[d, k, 1] * TRACK_PITCH
    meas[g, record, M_U_APPLIED] = held[g]


@jit_inline
def benchmark_measure_lanes(Cy, x, disturbances, held, y2, meas, g0: int, k: int, record: int, lo: int, hi: int,
                            full: bool) -> None:
    """The measurement of lanes [lo, hi) (x (nx, lanes), y2 (2, lanes) scratch; Cy's values (count, lanes)) at
    sample k into meas[g0 + i, record]: every field (benchmark_record_row) with ``full``, else y alone (the same y).
    disturbances: (output (D, n, 2), force (D, n, m), source (N,): each run's row of them)."""
    output, force, source = disturbances
    benchmark_output_lanes(Cy, x, y2, lo, hi, full)
    for i in range(lo, hi):
        g = g0 + i
        if full:
            benchmark_record_row(meas, g, source[g], record, k, y2[0, i], y2[1, i], output, force, held)
        else:
            meas[g, record, M_Y] = (y2[0, i] + output[source[g], k, 0]) * TRACK_PITCH


@jit_inline
def benchmark_advance_lanes(A, B, x, x_next, u, disturbances, plant_input, held, g0: int, k: int, lo: int,
                            hi: int) -> None:
    """x <- A x + B (u + force[k]) for lanes [lo, hi) (x, x_next (nx, lanes); u, plant_input (m, lanes): the
    commands [A] and scratch; A's and B's values (count, lanes)); held[g0 + i] = u[0, i]: lane i is run g0 + i of
    held and of disturbances (as benchmark_measure_lanes)."""
    force, source = disturbances[1], disturbances[2]
    m = u.shape[0]
    for j in range(m):
        for i in range(lo, hi):
            plant_input[j, i] = u[j, i] + force[source[g0 + i], k, j]
    for s in range(x.shape[0]):
        for i in range(lo, hi):
            x_next[s, i] = 0.0
    sparse_rows_into(A, x, x_next, lo, hi, A[0].shape[0])  # x_next = A x + B (u + force)
    sparse_rows_into(B, plant_input, x_next, lo, hi, B[0].shape[0])
    for s in range(x.shape[0]):
        for i in range(lo, hi):
            x[s, i] = x_next[s, i]
    for i in range(lo, hi):
        held[g0 + i] = u[0, i]


@jit_inline
def benchmark_measure_batch(Cy, x, disturbances, held, y2, meas, k: int, record: int, lo: int, hi: int) -> None:
    """The measurement rows meas[i, record] of runs [lo, hi) at sample k (benchmark_measure_lanes, every field;
    a node's one-sample record = 0): x (N, nx) and y2 (N, 2) as the batch's rows, one lane per run."""
    benchmark_measure_lanes(Cy, x.T, disturbances, held, y2.T, meas, 0, k, record, lo, hi, True)


@jit_inline
def benchmark_advance_batch(A, B, x, x_next, u, disturbances, plant_input, held, k: int, lo: int,
                            hi: int) -> None:
    """benchmark_advance_lanes for runs [lo, hi) of the batch's rows (x, x_next (N, nx); u, plant_input (N, m))."""
    benchmark_advance_lanes(A, B, x.T, x_next.T, u.T, disturbances, plant_input.T, held, 0, k, lo, hi)
