"""The benchmark plant's per-sample kernels: a discrete LTI plant per run, stepped with hdd_common.lti's kernels.

A batch of N runs is a set of arrays with one leading row per run (``BenchmarkBatch``): the plant matrices A (N, nx,
nx), B (N, nx, m), the read-out Cy (N, 2, nx) = (the plant's C; the velocity's) with Dy = 0 (N, 2, m), the state x
(N, nx) and the disturbance sequences precomputed per run from its seed
(hdd_plant_pkg.benchmark.run.benchmark_disturbances). Few arguments: the node calls these every sample, and numba's
dispatch costs per argument.
The order of one sample is the reference loop's (hdd_tools.analysis.benchmark_reference.closed_loop_into):

    measure:  pes = C x + d_out[k]                [track];  y = pes * track pitch   [m]
    control:  m commands u (a single-rate controller repeats its u into every input)
    advance:  x <- A x + B (u + force[k])

A single run (the plant node, the in-process simulator) is a batch of one, so a batch row is the run alone.
"""
from __future__ import annotations

from hdd_common.jit import jit_inline
from hdd_common.lti import stacked_affine_map_row
from hdd_plant_pkg.benchmark.parameter_sets import SAMPLE_TIME, TRACK_PITCH
from hdd_plant_pkg.kernels import M_FRICTION, M_NOISE, M_Q, M_T, M_U_APPLIED, M_V, M_W_IN, M_W_OUT, M_Y, M_Z


@jit_inline
def benchmark_measure_batch(Cy, Dy, x, zero_u, output, force, held, y2, meas, k: int, record: int, lo: int,
                            hi: int) -> None:
    """The measurement rows meas[i, record] of runs [lo, hi) at sample k (layout hdd_plant_pkg.kernels.M_*; the
    engine's record = k, a node's one-sample record = 0), in metres: y = (C x + output[k, 0]) * track pitch,
    q = C x * track pitch, q' = Cv x * track pitch, w_in = force[k, 0] [A], w_out = output[k, 0] (every output
    disturbance) and noise = output[k, 1] (its sensor-noise part) in metres, u_applied = the first command held
    over the last sample; z = friction = 0 (no friction in this plant). zero_u (1, m): zeros; y2 (N, 2): scratch
    of the output equation."""
    for i in range(lo, hi):  # rows, not row views (see hdd_common.lti.affine_map_row)
        stacked_affine_map_row(Cy, Dy, x, zero_u, y2, i, 0)  # y2 = Cy x + Dy 0, the output equation
        position = y2[i, 0]
        pes = position + output[i, k, 0]
        meas[i, record, M_T] = float(k) * SAMPLE_TIME
        meas[i, record, M_Y] = pes * TRACK_PITCH
        meas[i, record, M_Q] = position * TRACK_PITCH
        meas[i, record, M_V] = y2[i, 1] * TRACK_PITCH
        meas[i, record, M_Z] = 0.0
        meas[i, record, M_FRICTION] = 0.0
        meas[i, record, M_W_IN] = force[i, k, 0]
        meas[i, record, M_W_OUT] = output[i, k, 0] * TRACK_PITCH
        meas[i, record, M_NOISE] = output[i, k, 1] * TRACK_PITCH
        meas[i, record, M_U_APPLIED] = held[i]


@jit_inline
def benchmark_advance_batch(A, B, x, x_next, u, force, plant_input, held, k: int, lo: int, hi: int) -> None:
    """x <- A x + B (u + force[k]) for runs [lo, hi) (u: (N, m) commands [A]; plant_input (N, m) scratch);
    held[i] = u[i, 0]."""
    m = u.shape[1]
    nx = x.shape[1]
    for i in range(lo, hi):
        for j in range(m):
            plant_input[i, j] = u[i, j] + force[i, k, j]
        stacked_affine_map_row(A, B, x, plant_input, x_next, i, i)  # x_next = A x + B (u + force)
        for s in range(nx):
            x[i, s] = x_next[i, s]
        held[i] = u[i, 0]
