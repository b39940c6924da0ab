"""The plant's per-sample kernels: the one implementation of the VCM + LuGre + disturbances sample step.

A run's plant is two float vectors: its parameters ``pp`` (layout ``P_*``) and its state ``ps`` (layout ``S_*``).
The functions below step one run; the ``*_batch`` kernels step every row of (runs, ...) arrays, so a single run (a
node, the in-process simulator) is a batch of one and a batch row is the same arithmetic as the run alone.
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


@jit
def vcm_integrate(pp, q: float, v: float, z: float, u: float, t0: float) -> tuple[float, float, float]:
    """(q, q', z) at t0 + Te from (q, q', z) at t0 with u held: P_SUBSTEPS classical RK4 steps (unrolled: the
    plant's hot path, 16 right-hand sides per sample)."""
    s0, s1, s2, fc, fs_fc, inv_vs = pp[P_S0], pp[P_S1], pp[P_S2], pp[P_FC], pp[P_FS_FC], pp[P_INV_VS]
    inv_mass = pp[P_INV_M]
    w_kind, w_amp, w_t0, w_f = int(pp[P_W_KIND]), pp[P_W_AMP], pp[P_W_T0], pp[P_W_F]
    substeps = int(pp[P_SUBSTEPS])
    h = pp[P_TE] / substeps
    half = 0.5 * h
    sixth = h / 6.0
    for j in range(substeps):
        t = t0 + j * h
        zd1, f1 = lugre_rates(v, z, s0, s1, s2, fc, fs_fc, inv_vs)
        a1 = (u + input_disturbance_at(w_kind, w_amp, w_t0, w_f, t) - f1) * inv_mass
        q2, v2, z2 = q + half * v, v + half * a1, z + half * zd1
        zd2, f2 = lugre_rates(v2, z2, s0, s1, s2, fc, fs_fc, inv_vs)
        a2 = (u + input_disturbance_at(w_kind, w_amp, w_t0, w_f, t + half) - f2) * inv_mass
        q3, v3, z3 = q + half * v2, v + half * a2, z + half * zd2
        zd3, f3 = lugre_rates(v3, z3, s0, s1, s2, fc, fs_fc, inv_vs)
        a3 = (u + input_disturbance_at(w_kind, w_amp, w_t0, w_f, t + half) - f3) * inv_mass
        q4, v4, z4 = q + h * v3, v + h * a3, z + h * zd3
        zd4, f4 = lugre_rates(v4, z4, s0, s1, s2, fc, fs_fc, inv_vs)
        a4 = (u + input_disturbance_at(w_kind, w_amp, w_t0, w_f, t + h) - f4) * inv_mass
        q = q + sixth * (v + 2.0 * v2 + 2.0 * v3 + v4)
        v = v + sixth * (a1 + 2.0 * a2 + 2.0 * a3 + a4)
        z = z + sixth * (zd1 + 2.0 * zd2 + 2.0 * zd3 + zd4)
    return q, v, z


@jit
def plant_measure(pp, ps, noise: float, out) -> None:  # type: ignore[no-untyped-def]
    """Fill ``out`` (layout M_*) with the measurement y_k = q + w_out + noise_k and the true state at t_k."""
    t = ps[S_K] * pp[P_TE]
    q, v, z = ps[S_Q], ps[S_V], ps[S_Z]
    w_out = output_pulse_at(pp[P_WOUT_AMP], pp[P_WOUT_T], pp[P_WOUT_W], t)
    out[M_T] = t
    out[M_Y] = q + w_out + noise
    out[M_Q] = q
    out[M_V] = v
    out[M_Z] = z
    out[M_FRICTION] = lugre_rates(v, z, pp[P_S0], pp[P_S1], pp[P_S2], pp[P_FC], pp[P_FS_FC], pp[P_INV_VS])[1]
    out[M_W_IN] = input_disturbance_at(int(pp[P_W_KIND]), pp[P_W_AMP], pp[P_W_T0], pp[P_W_F], t)
    out[M_W_OUT] = w_out
    out[M_NOISE] = noise
    out[M_U_APPLIED] = ps[S_U_HELD]


@jit
def plant_advance(pp, ps, u: float) -> None:  # type: ignore[no-untyped-def]
    """Hold sat(u) over [t_k, t_{k+1}) and integrate the state to sample k+1."""
    u_held = sat(u, pp[P_U_MAX])
    q, v, z = vcm_integrate(pp, ps[S_Q], ps[S_V], ps[S_Z], u_held, ps[S_K] * pp[P_TE])
    ps[S_Q] = q
    ps[S_V] = v
    ps[S_Z] = z
    ps[S_U_HELD] = u_held
    ps[S_K] = ps[S_K] + 1.0


@jit
def plant_measure_batch(pp, ps, noise, out) -> None:  # type: ignore[no-untyped-def]
    """plant_measure for every run (rows of (runs, ...) arrays; noise is (runs,))."""
    for i in range(ps.shape[0]):
        plant_measure(pp[i], ps[i], noise[i], out[i])


@jit
def plant_advance_batch(pp, ps, u) -> None:  # type: ignore[no-untyped-def]
    """plant_advance for every run (u is (runs,))."""
    for i in range(ps.shape[0]):
        plant_advance(pp[i], ps[i], u[i])


def initial_state() -> np.ndarray:
    """A plant state at rest at the origin, sample 0 (all initial conditions zero)."""
    return np.zeros(PLANT_STATE)
