"""The plant's per-sample kernels: the one implementation of the VCM + LuGre + disturbances sample step.

A batch of runs is two arrays: their parameters ``pp`` (P, N) (layout ``P_*``: one row per parameter, one column
per run) and their states ``ps`` (S, N) (layout ``S_*``). The kernels step the runs [lo, hi) of a batch, so a single
run (a node, the in-process simulator) is a batch of one and a batch column is the same arithmetic as the run
alone.
Lock-step protocol: ``measure`` gives y_k at t_k = k Te; the controller answers u_k; ``advance`` holds sat(u_k)
over [t_k, t_{k+1}) and integrates it with ``substeps`` classical RK4 steps of
q' = v,  v' = (u + w_in(t) - F(v, z)) / M,  z' = LuGre z'(v, z).
"""
from __future__ import annotations

import numpy as np

from hdd_common.jit import jit
from hdd_common.saturation import sat
from hdd_plant_pkg.disturbances import input_disturbance_at, output_pulse_at
from hdd_plant_pkg.lugre import lugre_rates

# Parameter vector: sample time, RK4 sub-steps, LuGre (s0, s1, s2, fc, fs - fc, 1/vs), 1/M, input disturbance
# (kind code, amplitude, start time, frequency), output pulse (amplitude, time, width), actuator limit.
(P_TE, P_SUBSTEPS, P_S0, P_S1, P_S2, P_FC, P_FS_FC, P_INV_VS, P_INV_M, P_W_KIND, P_W_AMP, P_W_T0, P_W_F,
 P_WOUT_AMP, P_WOUT_T, P_WOUT_W, P_U_MAX) = range(17)
PLANT_PARAMS = 17
# State vector: q, q', z at t_k, the command held over the last interval, the sample index k.
S_Q, S_V, S_Z, S_U_HELD, S_K = range(5)
PLANT_STATE = 5
# A measurement row: what PlantSample / PlantState.msg carry.
M_T, M_Y, M_Q, M_V, M_Z, M_FRICTION, M_W_IN, M_W_OUT, M_NOISE, M_U_APPLIED = range(10)
MEASUREMENT_FIELDS = ("t", "y", "q", "q_dot", "z", "friction", "w_in", "w_out", "noise", "u_applied")


# Scratch rows of plant_advance_batch: per run, the RK4 stages' velocities, deflections and their rates, and the
# RK4 step h = Te / substeps (divided once per sample, not in each of the 16 stages).
(W_T0, W_U, W_V2, W_V3, W_V4, W_Z2, W_Z3, W_Z4, W_A1, W_A2, W_A3, W_A4, W_ZD1, W_ZD2, W_ZD3, W_ZD4, W_H) = range(17)
PLANT_WORK = 17


@jit
def _stage(pp, ps, work, lo: int, hi: int, v_row: int, z_row: int, dt_stage: float, zd_row: int, a_row: int,  # type: ignore[no-untyped-def]
           next_v: int, next_z: int, step: float, sub: float) -> None:
    """One RK4 stage for runs [lo, hi): (z', F) at the stage's (v, z) (rows of ``work``; -1: the state itself),
    a = (u + w_in(t) - F) / M at t = t0 + sub h + dt_stage h, and the next stage's v + step h a, z + step h z'."""
    for i in range(lo, hi):
        h = work[W_H, i]
        v = ps[S_V, i] if v_row < 0 else work[v_row, i]
        z = ps[S_Z, i] if z_row < 0 else work[z_row, i]
        zd, f = lugre_rates(v, z, pp[P_S0, i], pp[P_S1, i], pp[P_S2, i], pp[P_FC, i], pp[P_FS_FC, i], pp[P_INV_VS, i])
        t = work[W_T0, i] + sub * h
        if dt_stage != 0.0:
            t = t + dt_stage * h
        a = (work[W_U, i] + input_disturbance_at(int(pp[P_W_KIND, i]), pp[P_W_AMP, i], pp[P_W_T0, i],
                                                 pp[P_W_F, i], t) - f) * pp[P_INV_M, i]
        work[zd_row, i] = zd
        work[a_row, i] = a
        if next_v >= 0:
            work[next_v, i] = ps[S_V, i] + (step * h) * a
            work[next_z, i] = ps[S_Z, i] + (step * h) * zd


@jit
def plant_advance_batch(pp, ps, u, work, lo: int, hi: int) -> None:  # type: ignore[no-untyped-def]
    """Hold sat(u_i) over [t_k, t_{k+1}) and integrate runs [lo, hi) to sample k+1: P_SUBSTEPS classical RK4 steps
    of q' = v, v' = (u + w_in(t) - F(v, z)) / M, z' = LuGre z'(v, z) each (pp: (P, N), ps: (S, N), u: (N,), work:
    (PLANT_WORK, N) scratch). The stages are loops over the runs, so that the runs' independent chains of exps and
    divisions overlap in the CPU; each run's arithmetic is that of the run alone."""
    substeps = 0
    for i in range(lo, hi):
        work[W_U, i] = sat(u[i], pp[P_U_MAX, i])
        work[W_T0, i] = ps[S_K, i] * pp[P_TE, i]
        work[W_H, i] = pp[P_TE, i] / pp[P_SUBSTEPS, i]
        substeps = max(substeps, int(pp[P_SUBSTEPS, i]))
    for j in range(substeps):
        # half h = 0.5 h and h: the stage offsets of t and the state steps (step * h is 0.5 * h or 1.0 * h).
        _stage(pp, ps, work, lo, hi, -1, -1, 0.0, W_ZD1, W_A1, W_V2, W_Z2, 0.5, float(j))
        _stage(pp, ps, work, lo, hi, W_V2, W_Z2, 0.5, W_ZD2, W_A2, W_V3, W_Z3, 0.5, float(j))
        _stage(pp, ps, work, lo, hi, W_V3, W_Z3, 0.5, W_ZD3, W_A3, W_V4, W_Z4, 1.0, float(j))
        _stage(pp, ps, work, lo, hi, W_V4, W_Z4, 1.0, W_ZD4, W_A4, -1, -1, 1.0, float(j))
        for i in range(lo, hi):
            sixth = work[W_H, i] / 6.0
            v = ps[S_V, i]
            ps[S_Q, i] = ps[S_Q, i] + sixth * (v + 2.0 * work[W_V2, i] + 2.0 * work[W_V3, i] + work[W_V4, i])
            ps[S_V, i] = v + sixth * (work[W_A1, i] + 2.0 * work[W_A2, i] + 2.0 * work[W_A3, i] + work[W_A4, i])
            ps[S_Z, i] = ps[S_Z, i] + sixth * (work[W_ZD1, i] + 2.0 * work[W_ZD2, i] + 2.0 * work[W_ZD3, i]
                                               + work[W_ZD4, i])
    for i in range(lo, hi):
        ps[S_U_HELD, i] = work[W_U, i]
        ps[S_K, i] = ps[S_K, i] + 1.0


@jit
def plant_measure_batch(pp, ps, noise, out, k: int, lo: int, hi: int) -> None:  # type: ignore[no-untyped-def]
    """The measurement rows of runs [lo, hi) at their sample: out[i, k] (layout M_*) = t_k, y_k = q + w_out +
    noise[i, k], the true state, the friction, the disturbances and the held command (pp: (P, N), ps: (S, N),
    noise: (N, n), out: (N, n, 10))."""
    for i in range(lo, hi):
        t = ps[S_K, i] * pp[P_TE, i]
        q, v, z = ps[S_Q, i], ps[S_V, i], ps[S_Z, i]
        w_out = output_pulse_at(pp[P_WOUT_AMP, i], pp[P_WOUT_T, i], pp[P_WOUT_W, i], t)
        nz = noise[i, k]
        out[i, k, M_T] = t
        out[i, k, M_Y] = q + w_out + nz
        out[i, k, M_Q] = q
        out[i, k, M_V] = v
        out[i, k, M_Z] = z
        out[i, k, M_FRICTION] = lugre_rates(v, z, pp[P_S0, i], pp[P_S1, i], pp[P_S2, i], pp[P_FC, i], pp[P_FS_FC, i],
                                      pp[P_INV_VS, i])[1]
        out[i, k, M_W_IN] = input_disturbance_at(int(pp[P_W_KIND, i]), pp[P_W_AMP, i], pp[P_W_T0, i], pp[P_W_F, i], t)
        out[i, k, M_W_OUT] = w_out
        out[i, k, M_NOISE] = nz
        out[i, k, M_U_APPLIED] = ps[S_U_HELD, i]


def initial_state(runs: int = 1) -> np.ndarray:
    """(S, runs) plant states at rest at the origin, sample 0 (all initial conditions zero)."""
    return np.zeros((PLANT_STATE, runs))
