"""The plant's per-sample kernels: the one implementation of the VCM + LuGre + disturbances sample step.

A batch of runs is two arrays: their parameters ``pp`` (P, N) (layout ``P_*``: one row per parameter, one column
per run) and their states ``ps`` (S, N) (layout ``S_*``). The kernels step the runs [lo, hi) of a batch, so a single
run (a node, the in-process simulator) is a batch of one and a batch column is the same arithmetic as the run
alone.
Lock-step protocol: ``measure`` gives y_k at t_k = k Te; the controller answers u_k; ``advance`` holds sat(u_k)
over [t_k, t_{k+1}) and integrates it with ``substeps`` classical RK4 steps of
q' = v,  v' = (u + w_in(t) - F(v, z) r(q)) / M,  z' = LuGre z'(v, z),
with the friction ripple r(q) = 1 + a sin(k q) evaluated at each RK4 sub-step's start position (a = 0: r = 1).
"""
from __future__ import annotations

import numpy as np

from hdd_common.jit import jit, jit_ieee, jit_inline
from hdd_common.layouts.plant_measurement import (  # the row's layout, also importable from here
    M_FRICTION as M_FRICTION, M_NOISE as M_NOISE, M_Q as M_Q, M_T as M_T, M_U_APPLIED as M_U_APPLIED, M_V as M_V,
    M_W_IN as M_W_IN, M_W_OUT as M_W_OUT, M_Y as M_Y, M_Z as M_Z, MEASUREMENT_FIELDS as MEASUREMENT_FIELDS)
from hdd_common.saturation import sat
from hdd_plant_pkg.disturbances import input_disturbance_at, output_pulse_at
from hdd_plant_pkg.lugre import friction_ripple_factor, lugre_rates

# Parameter vector: sample time, RK4 sub-steps, LuGre (s0, s1, s2, fc, fs - fc, 1/vs), 1/M, input disturbance
# (kind code, amplitude, start time, frequency), output pulse (amplitude, time, width), actuator limit, friction
# ripple (relative amplitude a, wavenumber k = 2 pi / wavelength).
(P_TE, P_SUBSTEPS, P_S0, P_S1, P_S2, P_FC, P_FS_FC, P_INV_VS, P_INV_M, P_W_KIND, P_W_AMP, P_W_T0, P_W_F,
 P_WOUT_AMP, P_WOUT_T, P_WOUT_W, P_U_MAX, P_RIPPLE_AMP, P_RIPPLE_K) = range(19)
PLANT_PARAMS = 19
# State vector: q, q', z at t_k, the command held over the last interval, the sample index k.
S_Q, S_V, S_Z, S_U_HELD, S_K = range(5)
PLANT_STATE = 5


# Scratch rows of plant_advance_batch: per run, the held command, t_k, the RK4 step h = Te / substeps (divided once
# per sample), the input disturbance at the three stage times of the current sub-step (t, t + h/2, t + h), and the
# RK4 stages' velocities v2..v4, deflections z2..z4, accelerations a1..a4 and deflection rates zd1..zd4, the
# friction ripple factor of the current sub-step.
(W_U, W_T0, W_H, W_IN_A, W_IN_B, W_IN_C, W_V2, W_V3, W_V4, W_Z2, W_Z3, W_Z4, W_A1, W_A2, W_A3, W_A4, W_ZD1, W_ZD2,
 W_ZD3, W_ZD4, W_RIPPLE) = range(21)
PLANT_WORK = 21


@jit
def _input_disturbances(pp, work, sub: float, lo: int, hi: int) -> None:
    """w_in at sub-step ``sub``'s stage times t_a = t_k + sub h, t_a + h/2 and t_a + h for runs [lo, hi), into
    work rows W_IN_A..W_IN_C. A loop of its own: the sine's libm call would keep the RK4 loop from vectorizing."""
    for i in range(lo, hi):
        h = work[W_H, i]
        t = work[W_T0, i] + sub * h
        kind, amplitude, start, frequency = int(pp[P_W_KIND, i]), pp[P_W_AMP, i], pp[P_W_T0, i], pp[P_W_F, i]
        work[W_IN_A, i] = input_disturbance_at(kind, amplitude, start, frequency, t)
        work[W_IN_B, i] = input_disturbance_at(kind, amplitude, start, frequency, t + 0.5 * h)
        work[W_IN_C, i] = input_disturbance_at(kind, amplitude, start, frequency, t + 1.0 * h)


@jit_inline
def _rk4_stage(pp, ps, work, lo: int, hi: int, source, v_row: int, z_row: int, w_in_row: int, zd_row: int,
               a_row: int, next_v: int, next_z: int, step: float) -> None:
    """One RK4 stage for runs [lo, hi): (z', a) at the stage's (v, z) (rows v_row, z_row of ``source``: the
    state ps or the scratch work) into work rows zd_row, a_row, a = (u + w_in - F) / M with w_in from w_in_row,
    and, unless next_v < 0, the next stage's v + step h a, z + step h z' into rows next_v, next_z.

    A loop LLVM vectorises (unsigned indices: no negative-index wraparound; IEEE division: no raise;
    polynomial_exp: no libm call), each lane doing exactly the scalar arithmetic of its run. Inlined with constant
    rows, so each stage compiles to its own loop."""
    for i in range(np.uint64(lo), np.uint64(hi)):
        zd, f = lugre_rates(source[v_row, i], source[z_row, i], pp[P_S0, i], pp[P_S1, i], pp[P_S2, i], pp[P_FC, i],
                            pp[P_FS_FC, i], pp[P_INV_VS, i])
        a = (work[W_U, i] + work[w_in_row, i] - f * work[W_RIPPLE, i]) * pp[P_INV_M, i]
        work[zd_row, i] = zd
        work[a_row, i] = a
        if next_v >= 0:
            step_h = step * work[W_H, i]
            work[next_v, i] = ps[S_V, i] + step_h * a
            work[next_z, i] = ps[S_Z, i] + step_h * zd


@jit_ieee
def _rk4_step(pp, ps, work, lo: int, hi: int) -> None:
    """One classical RK4 step of h = work[W_H] for runs [lo, hi), the input disturbances given per stage.

    Stage by stage rather than a run's four stages at once: a stage is a long dependent chain (exp, division), and
    the CPU overlaps the chains of consecutive iterations only when an iteration is short."""
    _rk4_stage(pp, ps, work, lo, hi, ps, S_V, S_Z, W_IN_A, W_ZD1, W_A1, W_V2, W_Z2, 0.5)
    _rk4_stage(pp, ps, work, lo, hi, work, W_V2, W_Z2, W_IN_B, W_ZD2, W_A2, W_V3, W_Z3, 0.5)
    _rk4_stage(pp, ps, work, lo, hi, work, W_V3, W_Z3, W_IN_B, W_ZD3, W_A3, W_V4, W_Z4, 1.0)
    _rk4_stage(pp, ps, work, lo, hi, work, W_V4, W_Z4, W_IN_C, W_ZD4, W_A4, -1, -1, 1.0)
    for i in range(np.uint64(lo), np.uint64(hi)):
        sixth = work[W_H, i] / 6.0
        v = ps[S_V, i]
        ps[S_Q, i] = ps[S_Q, i] + sixth * (v + 2.0 * work[W_V2, i] + 2.0 * work[W_V3, i] + work[W_V4, i])
        ps[S_V, i] = v + sixth * (work[W_A1, i] + 2.0 * work[W_A2, i] + 2.0 * work[W_A3, i] + work[W_A4, i])
        ps[S_Z, i] = ps[S_Z, i] + sixth * (work[W_ZD1, i] + 2.0 * work[W_ZD2, i] + 2.0 * work[W_ZD3, i]
                                           + work[W_ZD4, i])


@jit
def plant_advance_batch(pp, ps, u, work, lo: int, hi: int) -> None:
    """Hold sat(u_i) over [t_k, t_{k+1}) and integrate runs [lo, hi) to sample k+1: P_SUBSTEPS classical RK4 steps
    of q' = v, v' = (u + w_in(t) - F(v, z)) / M, z' = LuGre z'(v, z) each (pp: (P, N), ps: (S, N), u: (N,), work:
    (PLANT_WORK, N) scratch). Each run's arithmetic is that of the run alone, whatever runs share the batch."""
    substeps = 0
    disturbed = False
    rippled = False
    for i in range(lo, hi):
        work[W_U, i] = sat(u[i], pp[P_U_MAX, i])
        work[W_T0, i] = ps[S_K, i] * pp[P_TE, i]
        work[W_H, i] = pp[P_TE, i] / pp[P_SUBSTEPS, i]
        work[W_RIPPLE, i] = 1.0  # exact: F * 1.0 == F, so a run without ripple keeps its bits
        substeps = max(substeps, int(pp[P_SUBSTEPS, i]))
        disturbed = disturbed or int(pp[P_W_KIND, i]) != 0
        rippled = rippled or pp[P_RIPPLE_AMP, i] != 0.0
    if not disturbed:  # every run's w_in is input_disturbance_at's 0.0 (kind none) at every stage: set it once
        for i in range(lo, hi):
            work[W_IN_A, i] = 0.0
            work[W_IN_B, i] = 0.0
            work[W_IN_C, i] = 0.0
    for j in range(substeps):
        if disturbed:
            _input_disturbances(pp, work, float(j), lo, hi)
        if rippled:  # its own loop, as the disturbances: the sine's libm call would keep the RK4 loop scalar
            for i in range(lo, hi):
                work[W_RIPPLE, i] = friction_ripple_factor(ps[S_Q, i], pp[P_RIPPLE_AMP, i], pp[P_RIPPLE_K, i])
        _rk4_step(pp, ps, work, lo, hi)
    for i in range(lo, hi):
        ps[S_U_HELD, i] = work[W_U, i]
        ps[S_K, i] = ps[S_K, i] + 1.0


@jit
def plant_measure_batch(pp, ps, noise, out, k: int, lo: int, hi: int) -> None:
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
        friction = lugre_rates(v, z, pp[P_S0, i], pp[P_S1, i], pp[P_S2, i], pp[P_FC, i], pp[P_FS_FC, i],
                               pp[P_INV_VS, i])[1]
        if pp[P_RIPPLE_AMP, i] != 0.0:
            friction = friction * friction_ripple_factor(q, pp[P_RIPPLE_AMP, i], pp[P_RIPPLE_K, i])
        out[i, k, M_FRICTION] = friction
        out[i, k, M_W_IN] = input_disturbance_at(int(pp[P_W_KIND, i]), pp[P_W_AMP, i], pp[P_W_T0, i], pp[P_W_F, i], t)
        out[i, k, M_W_OUT] = w_out
        out[i, k, M_NOISE] = nz
        out[i, k, M_U_APPLIED] = ps[S_U_HELD, i]


def initial_state(runs: int = 1) -> np.ndarray:
    """(S, runs) plant states at rest at the origin, sample 0 (all initial conditions zero)."""
    return np.zeros((PLANT_STATE, runs))
