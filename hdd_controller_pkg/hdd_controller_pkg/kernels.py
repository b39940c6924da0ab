"""The controller's per-sample kernel: the one implementation of every control law's sample step.

A run's controller is two float vectors: its parameters ``cp`` (layout ``C_*``; the RBF centres at the end) and its
state ``cs`` (layout ``X_*``; the NN weights W and features sigma at the end). ``control_update`` computes u_k from
y_k for one run; ``control_update_batch`` does it for every row of (runs, ...) arrays, so a single run (the node,
the in-process simulator) is a batch of one and a batch row is the same arithmetic as the run alone.

Per sample: the reference (reference.py), the filtered velocity estimate (derivative.py), e1 = qd - y,
e1' = qd' - v, then the law:

* PD (pd.py): u = Kp e1 + Kd e1' (+ a decaying offset after a bumpless switch);
* RISE-NN (rise.py, nn.py): e2 = e1' + alpha1 e1, u = F_hat + mu, RISE's integral with anti-windup;
* PID: u = Kp e1 + I + Kd e1' + Kff qd'', I_{k+1} = I_k + Te Ki e1 with anti-windup (anti_windup.py).

``baseline_update`` is the HDD benchmark's example controller (benchmark_baseline.py): a discrete state space from
the error [track] to one command per plant input, stepped with hdd_common.lti's sums on runs side by side as lanes
(``baseline_update_lanes``; the node is one lane and sends its two half-sample commands in VcmCommand.u_inputs).
``state_space_update`` is the generic state-space law (state_space.py): the same step on the matrices of a file,
after a bumpless state step on its first sample.
"""
from __future__ import annotations

import numpy as np

from hdd_common.jit import jit, jit_inline
from hdd_common.layouts.controller_output import (  # the row's layout, also importable from here
    OUTPUT_FIELDS as OUTPUT_FIELDS, O_E1 as O_E1, O_E1_DOT as O_E1_DOT, O_E2 as O_E2, O_MU as O_MU, O_NN as O_NN,
    O_QD as O_QD, O_QD_DDOT as O_QD_DDOT, O_QD_DOT as O_QD_DOT, O_SATURATED as O_SATURATED, O_U as O_U,
    O_U_RAW as O_U_RAW, O_W_NORM as O_W_NORM, O_Y as O_Y)
from hdd_common.lti import stacked_affine_map_row
from hdd_common.saturation import sat
from hdd_controller_pkg.anti_windup import integral_next
from hdd_controller_pkg.derivative import filtered_difference
from hdd_controller_pkg.nn import (NN_ACTIVE, NN_E2, NN_F_HAT, NN_KAPPA, NN_SCRATCH, NN_STEP_GAIN, NN_W_SIGMA, NN_WW,
                                   nn_features, nn_weight_step_rows)
from hdd_controller_pkg.pd import pd_law
from hdd_controller_pkg.reference import reference_at
from hdd_controller_pkg.rise import rise_output, rise_rate

LAW_PD, LAW_RISE_NN, LAW_PID, LAW_BENCHMARK_BASELINE, LAW_STATE_SPACE = range(5)
LAWS = ("pd", "rise_nn", "pid", "benchmark_baseline", "state_space")  # index = the law code in C_LAW

# Parameter vector. Reference: kind code, target, step time, amplitude, w, a w, -a w w. Derivative filter pole.
# PD: Kp, Kd, decay of the bumpless offset per sample. RISE: alpha1, ks + 1, alpha2, beta1. PID: Kp, Ki, Kd, Kff.
# Anti-windup: strategy code, tracking time constant, integral limits. NN: enabled, K, kappa, input scales,
# 1/(2 w^2), weights (L + 1); the 3 L centre coordinates follow at C_CENTRES.
(C_LAW, C_TE, C_U_MAX, C_REF_KIND, C_REF_TARGET, C_REF_STEP_TIME, C_REF_AMP, C_REF_W, C_REF_AW, C_REF_MAWW,
 C_POLE, C_KP, C_KD, C_OFFSET_DECAY, C_ALPHA1, C_RISE_GAIN, C_ALPHA2, C_BETA1, C_PID_KP, C_PID_KI, C_PID_KD,
 C_PID_KFF, C_AW, C_AW_TT, C_I_MIN, C_I_MAX, C_NN_ENABLED, C_NN_K, C_NN_KAPPA, C_SQ, C_SV, C_SA, C_INV_TWO_W2,
 C_NN_SIZE, C_CENTRES) = range(35)

# State vector: the last sample index (-1 before the first) and its command, the derivative filter (has y_{k-1},
# y_{k-1}, v), RISE (has e2_0, e2_0), the integral (RISE's or the PID's), the PD offset, a pending bumpless switch
# and its target command, F_hat, the sigma cache (valid, x0, x1, x2); W (L + 1) at X_W, sigma (L + 1) after it.
(X_LAST_K, X_LAST_U, X_HAS_PREVIOUS, X_PREVIOUS, X_VELOCITY, X_HAS_E2_0, X_E2_0, X_INTEGRAL, X_OFFSET, X_BUMPLESS,
 X_BUMPLESS_TARGET, X_F_HAT, X_CACHE, X_W) = (0, 1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 11, 12, 16)



def parameter_size(nn_size: int) -> int:
    """Length of a parameter vector for networks of ``nn_size`` weights (L + 1)."""
    return C_CENTRES + 3 * max(nn_size - 1, 0)


def state_size(nn_size: int) -> int:
    """Length of a state vector for networks of ``nn_size`` weights."""
    return X_W + 2 * nn_size


def continue_state(new, old, same_law: bool, same_network: bool) -> None:
    """Hand a run's controller state ``old`` over to the state ``new`` of its retuned controller (see
    controllers.retuned): the sample count, last command and velocity estimate always; the law's own state with the
    same law (the NN's with the same network size); else a bumpless switch to the last command."""
    new[X_LAST_K:X_VELOCITY + 1] = old[X_LAST_K:X_VELOCITY + 1]
    if same_law:
        new[X_HAS_E2_0:X_BUMPLESS_TARGET + 1] = old[X_HAS_E2_0:X_BUMPLESS_TARGET + 1]
        if same_network:
            new[X_F_HAT:] = old[X_F_HAT:]
    elif old[X_LAST_K] >= 0.0:
        new[X_BUMPLESS] = 1.0
        new[X_BUMPLESS_TARGET] = old[X_LAST_U]


def initial_state(nn_size: int) -> np.ndarray:
    """The state before the first sample."""
    cs = np.zeros(state_size(nn_size))
    cs[X_LAST_K] = -1.0
    return cs


@jit
def control_update_rows(cp, cs, k: float, ys, out, w_k, lo: int, hi: int, skip) -> None:
    """u_k for y_k of sample k, for the runs [lo, hi) of (runs, ...) arrays: per run i, fill ``out[i]`` (layout O_*)
    and ``w_k[i]`` (the NN weights W_k reported) from y_k = ``ys[i]``, advance ``cs[i]``. A run with skip[i] >= 0
    (a diverged one) is left alone; an empty ``skip`` skips none. control_update_rows_scratch with a scratch of
    its own (a loop calling it every sample passes one it keeps instead)."""
    control_update_rows_scratch(cp, cs, k, ys, out, w_k, lo, hi, skip, np.empty((NN_SCRATCH, hi - lo)))


@jit
def control_update_rows_scratch(cp, cs, k: float, ys, out, w_k, lo: int, hi: int, skip, scratch) -> None:
    """control_update_rows with the caller's (NN_SCRATCH, >= hi - lo) scratch, whose values it sets before use.

    The loop over the runs is inside: a kernel called once per run and sample, with row views as its arguments,
    spent more time on the arrays' reference counts (atomic, shared by the threads) than on the law (measured:
    PD 120 ns per update this way, 22 ns per run in the loop). The scratch is the caller's: its allocation, every
    sample, cost a one-run loop more than its law. The NN weights of the runs that have them are
    stepped after that loop, all together (nn_weight_step_rows): u_k uses F_hat_k, not the new weights. The runs
    [lo, hi) share one network size (C_NN_SIZE), as a batch's runs do (packing checks it)."""
    for r in range(hi - lo):
        scratch[NN_ACTIVE, r] = 0.0
    nn_size = 0
    for i in range(lo, hi):
        if skip.shape[0] != 0 and skip[i] >= 0:
            continue
        y = ys[i]
        te = cp[i, C_TE]
        u_max = cp[i, C_U_MAX]
        qd, qd_dot, qd_ddot = reference_at(int(cp[i, C_REF_KIND]), cp[i, C_REF_TARGET], cp[i, C_REF_STEP_TIME],
                                           cp[i, C_REF_AMP], cp[i, C_REF_W], cp[i, C_REF_AW], cp[i, C_REF_MAWW],
                                           k * te)
        v = cs[i, X_VELOCITY]
        if cs[i, X_HAS_PREVIOUS] != 0.0:
            v = filtered_difference(cp[i, C_POLE], te, cs[i, X_PREVIOUS], y, v)
            cs[i, X_VELOCITY] = v
        cs[i, X_PREVIOUS] = y
        cs[i, X_HAS_PREVIOUS] = 1.0
        cs[i, X_LAST_K] = k
        e1 = qd - y
        e1_dot = qd_dot - v
        law = int(cp[i, C_LAW])
        e2 = 0.0
        f_hat = 0.0
        w_norm = 0.0
        n = int(cp[i, C_NN_SIZE])
        if law == LAW_PD:
            mu = pd_law(cp[i, C_KP], cp[i, C_KD], e1, e1_dot)
            if cs[i, X_BUMPLESS] != 0.0:
                # PD has no state to absorb a switch: start from the last command and let the offset decay.
                cs[i, X_OFFSET] = cs[i, X_BUMPLESS_TARGET] - mu
                cs[i, X_BUMPLESS] = 0.0
            mu += cs[i, X_OFFSET]
            cs[i, X_OFFSET] = cs[i, X_OFFSET] * cp[i, C_OFFSET_DECAY]
            u_raw = mu
        elif law == LAW_RISE_NN:
            e2 = e1_dot + cp[i, C_ALPHA1] * e1
            gain = cp[i, C_RISE_GAIN]
            nn_on = cp[i, C_NN_ENABLED] != 0.0
            if cs[i, X_HAS_E2_0] == 0.0:
                cs[i, X_E2_0] = e2
                cs[i, X_HAS_E2_0] = 1.0
            if cs[i, X_BUMPLESS] != 0.0:
                # First sample after a switch: the RISE integral absorbs the difference, so u_k = u_(k-1).
                target = cs[i, X_BUMPLESS_TARGET] - (cs[i, X_F_HAT] if nn_on else 0.0)
                cs[i, X_INTEGRAL] = target - gain * (e2 - cs[i, X_E2_0])
                cs[i, X_BUMPLESS] = 0.0
            mu = rise_output(gain, e2, cs[i, X_E2_0], cs[i, X_INTEGRAL])
            if nn_on:
                f_hat = cs[i, X_F_HAT]
                nn_features(cp, cs, i, C_CENTRES, X_W + n, X_CACHE, n, cp[i, C_INV_TWO_W2], qd / cp[i, C_SQ],
                            qd_dot / cp[i, C_SV], qd_ddot / cp[i, C_SA])
                r = i - lo
                scratch[NN_ACTIVE, r] = 1.0
                scratch[NN_STEP_GAIN, r] = te * cp[i, C_NN_K]
                scratch[NN_KAPPA, r] = cp[i, C_NN_KAPPA]
                scratch[NN_E2, r] = e2
                scratch[NN_F_HAT, r] = f_hat
                nn_size = n  # a batch's runs share one network size (packing checks it)
            else:
                ww = 0.0  # W . W summed left to right, as nn_update does
                for j in range(n):
                    wj = cs[i, X_W + j]
                    w_k[i, j] = wj
                    ww += wj * wj
                w_norm = np.sqrt(ww)
            u_raw = f_hat + mu
            rate = rise_rate(gain, cp[i, C_ALPHA2], cp[i, C_BETA1], e2)
            cs[i, X_INTEGRAL] = integral_next(cs[i, X_INTEGRAL], te, rate, u_raw, sat(u_raw, u_max), int(cp[i, C_AW]),
                                              cp[i, C_AW_TT], cp[i, C_I_MIN], cp[i, C_I_MAX])
        else:
            proportional = cp[i, C_PID_KP] * e1 + cp[i, C_PID_KD] * e1_dot + cp[i, C_PID_KFF] * qd_ddot
            if cs[i, X_BUMPLESS] != 0.0:
                cs[i, X_INTEGRAL] = cs[i, X_BUMPLESS_TARGET] - proportional
                cs[i, X_BUMPLESS] = 0.0
            mu = proportional + cs[i, X_INTEGRAL]
            u_raw = mu
            cs[i, X_INTEGRAL] = integral_next(cs[i, X_INTEGRAL], te, cp[i, C_PID_KI] * e1, u_raw, sat(u_raw, u_max),
                                              int(cp[i, C_AW]), cp[i, C_AW_TT], cp[i, C_I_MIN], cp[i, C_I_MAX])
        out[i, O_QD] = qd
        out[i, O_QD_DOT] = qd_dot
        out[i, O_QD_DDOT] = qd_ddot
        out[i, O_Y] = y
        out[i, O_E1] = e1
        out[i, O_E1_DOT] = e1_dot
        out[i, O_E2] = e2
        out[i, O_MU] = mu
        out[i, O_NN] = f_hat
        out[i, O_W_NORM] = w_norm
        out[i, O_U_RAW] = u_raw
        out[i, O_U] = cs[i, X_LAST_U] = sat(u_raw, u_max)
        out[i, O_SATURATED] = 1.0 if abs(u_raw) > u_max else 0.0
    if nn_size > 0:
        nn_weight_step_rows(cs, w_k, lo, hi, scratch, X_W, X_W + nn_size, nn_size)
        for i in range(lo, hi):
            if scratch[NN_ACTIVE, i - lo] != 0.0:
                cs[i, X_F_HAT] = scratch[NN_F_HAT, i - lo] + cp[i, C_TE] * scratch[NN_W_SIGMA, i - lo]
                out[i, O_W_NORM] = np.sqrt(scratch[NN_WW, i - lo])


NONE_SKIPPED = np.empty(0, dtype=np.int64)


@jit
def control_update(cp, cs, k: float, y: float, out, w_k) -> None:
    """One run's update (1-D vectors cp, cs, out, w_k): control_update_rows on a batch of one."""
    ys = np.empty(1)
    ys[0] = y
    control_update_rows(cp.reshape(1, -1), cs.reshape(1, -1), k, ys, out.reshape(1, -1), w_k.reshape(1, -1), 0, 1,
                        NONE_SKIPPED)


@jit_inline
def shared_affine_lanes(M, N, x, u, out, lo: int, hi: int) -> None:
    """out[r, i] = M[r] x[:, i] + N[r] u[:, i] for lanes [lo, hi) of (states, lanes) arrays and matrices shared by
    the lanes: hdd_common.lti.affine_rows' sums (state terms then input terms, left to right, from +0.0) with the
    terms of zero entries left out, which changes no bit of a finite sum (hdd_plant_pkg.benchmark.kernels says
    why) and leaves the loop over the lanes inner and vectorised."""
    for r in range(M.shape[0]):
        for i in range(lo, hi):
            out[r, i] = 0.0
        for j in range(M.shape[1]):
            a = M[r, j]
            if a != 0.0:
                for i in range(lo, hi):
                    out[r, i] += a * x[j, i]
        for j in range(N.shape[1]):
            a = N[r, j]
            if a != 0.0:
                for i in range(lo, hi):
                    out[r, i] += a * u[j, i]


@jit_inline
def baseline_update_lanes(cp, cs, g0: int, lo: int, hi: int, k: float, ys, out, r: int, full: bool, A, B, C, D,
                          x, x_next, error, u, position_unit: float) -> None:
    """The benchmark baseline of lanes [lo, hi) (lane i = run g0 + i of cp, cs, out) for y_k = ys[i] [m] of sample
    k: error = (qd - y) / position_unit [track] (qd = 0 in track following), u[:, i] (one command per plant input,
    [A]) = C x + D error, x <- A x + B error (x, x_next (states, lanes); error (1, lanes), u (m, lanes)). With
    ``full``, ``out[g, r]`` gets the record (u = u_raw = the first command; no saturation: the benchmark's loop has
    none), else its qd alone."""
    for i in range(lo, hi):
        g = g0 + i
        qd, qd_dot, qd_ddot = reference_at(int(cp[g, C_REF_KIND]), cp[g, C_REF_TARGET], cp[g, C_REF_STEP_TIME],
                                           cp[g, C_REF_AMP], cp[g, C_REF_W], cp[g, C_REF_AW], cp[g, C_REF_MAWW],
                                           k * cp[g, C_TE])
        cs[g, X_LAST_K] = k
        e1 = qd - ys[i]
        error[0, i] = e1 / position_unit
        out[g, r, O_QD] = qd
        if full:
            for j in range(out.shape[2]):
                if j != O_QD:
                    out[g, r, j] = 0.0
            out[g, r, O_QD_DOT] = qd_dot
            out[g, r, O_QD_DDOT] = qd_ddot
            out[g, r, O_Y] = ys[i]
            out[g, r, O_E1] = e1
    shared_affine_lanes(C, D, x, error, u, lo, hi)  # u = C x + D e
    shared_affine_lanes(A, B, x, error, x_next, lo, hi)  # x_next = A x + B e
    for j in range(x.shape[0]):
        for i in range(lo, hi):
            x[j, i] = x_next[j, i]
    for i in range(lo, hi):
        g = g0 + i
        cs[g, X_LAST_U] = u[0, i]
        if full:
            out[g, r, O_MU] = u[0, i]
            out[g, r, O_U_RAW] = u[0, i]
            out[g, r, O_U] = u[0, i]


@jit
def baseline_update(cp, cs, k: float, y: float, out, A, B, C, D, x, x_next, error, u, position_unit: float
                    ) -> None:
    """One run's baseline (1-D vectors cp, cs, out, x, x_next, error, u): baseline_update_lanes on one lane."""
    ys = np.empty(1)
    ys[0] = y
    baseline_update_lanes(cp.reshape(1, -1), cs.reshape(1, -1), 0, 0, 1, k, ys, out.reshape(1, 1, -1), 0, True,
                          A, B, C, D, x.reshape(-1, 1), x_next.reshape(-1, 1), error.reshape(1, 1),
                          u.reshape(-1, 1), position_unit)


@jit_inline
def state_space_update_row(cp, cs, i: int, k: float, ys, out, r: int, full: bool, A, B, C, D, bumpless_gain, x,
                           x_next, error, u, input_unit: float) -> None:
    """The state-space law (state_space.py) of run i of (runs, ...) arrays for y_k = ys[i] [m] of sample k, with a
    law's matrices per run (A (runs, n, n), B (runs, n, 1), C (runs, m, n), D (runs, m, 1), bumpless_gain (runs, n,
    m)): on the first sample after a switch of controller_type (X_BUMPLESS), x[i] += bumpless_gain[i] (u_last -
    C x - D e) so every command equals the last command of the law before; then baseline_update_lanes' step with
    run i's matrices (u = C x + D e, x <- A x + B e) on the lane of run i (x, x_next (runs, n), error (runs, 1),
    u (runs, m) as their transposes)."""
    if cs[i, X_BUMPLESS] != 0.0:
        qd = reference_at(int(cp[i, C_REF_KIND]), cp[i, C_REF_TARGET], cp[i, C_REF_STEP_TIME], cp[i, C_REF_AMP],
                          cp[i, C_REF_W], cp[i, C_REF_AW], cp[i, C_REF_MAWW], k * cp[i, C_TE])[0]
        error[i, 0] = (qd - ys[i]) / input_unit
        stacked_affine_map_row(C, D, x, error, u, i, i)  # u = C x + D e
        for j in range(u.shape[1]):
            u[i, j] = cs[i, X_BUMPLESS_TARGET] - u[i, j]
        for s in range(x.shape[1]):
            acc = x[i, s]
            for j in range(u.shape[1]):
                acc += bumpless_gain[i, s, j] * u[i, j]
            x[i, s] = acc
        cs[i, X_BUMPLESS] = 0.0
    baseline_update_lanes(cp, cs, 0, i, i + 1, k, ys, out, r, full, A[i], B[i], C[i], D[i], x.T, x_next.T,
                          error.T, u.T, input_unit)


@jit
def state_space_update(cp, cs, k: float, y: float, out, A, B, C, D, bumpless_gain, x, x_next, error, u,
                       input_unit: float) -> None:
    """One run's state-space law (1-D vectors cp, cs, out, x, x_next, error, u; the law's 2-D matrices):
    state_space_update_row on a batch of one."""
    ys = np.empty(1)
    ys[0] = y
    state_space_update_row(cp.reshape(1, -1), cs.reshape(1, -1), 0, k, ys, out.reshape(1, 1, -1), 0, True,
                           A.reshape(1, A.shape[0], A.shape[1]), B.reshape(1, B.shape[0], B.shape[1]),
                           C.reshape(1, C.shape[0], C.shape[1]), D.reshape(1, D.shape[0], D.shape[1]),
                           bumpless_gain.reshape(1, bumpless_gain.shape[0], bumpless_gain.shape[1]),
                           x.reshape(1, -1), x_next.reshape(1, -1), error.reshape(1, -1), u.reshape(1, -1),
                           input_unit)


@jit
def control_update_batch(cp, cs, k: float, y, out, w_k) -> None:
    """control_update for every run (rows of (runs, ...) arrays; y is (runs,))."""
    control_update_rows(cp, cs, k, y, out, w_k, 0, cs.shape[0], NONE_SKIPPED)
