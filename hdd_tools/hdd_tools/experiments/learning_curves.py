"""Learning curves of long periodic runs: the tracking error period by period, without recording every sample.

A learning feedforward on a periodic task is judged as repetitive and iterative learning control are: by the
error of each period, over hundreds of periods. Recording 100,000+ samples of 23 signals per run would take
~20 MB a run, so this loop keeps only per-period sums. It is the engine's lock-step loop (hdd_tools.engine.loop:
measure, control, advance, each the same kernel function the nodes call), in the same order, with two
differences that change no value of a run that does not use them:

* per-period accumulators in place of the records (sum of e^2 and peak |e| of the true error e = qd - q, the
  weights' norm at the end of each period, peak |F_hat|, sum of u^2);
* an optional ideal friction feedforward F_ff, added to the controller's raw command before the saturation
  (u = sat(u_raw + F_ff)). Two oracles that know the plant's true friction (so they live here, not in a
  controller), both times the true friction ripple at the desired position r(qd):
  - FF_STATIC: the steady-state LuGre force at the desired velocity, g(qd') sign(qd') + s2 qd' (what the issue
    calls the ideal model-based feedforward);
  - FF_DYNAMIC: the true LuGre model driven by the desired velocity, F = s0 z_d + s1 z_d' + s2 qd' with
    z_d' = qd' - s0 |qd'| z_d / g(qd') integrated along the reference (forward Euler, the plant's sub-steps, qd'
    held over the sample): the friction the plant would have if it tracked perfectly, presliding included;
  - FF_INVERSE: FF_DYNAMIC plus the true inertia's M qd'': the plant's whole inverse dynamics along the reference,
    what the paper's NN is meant to approximate (f_d(x_d)), the bound on any feedforward of x_d.

The noise is drawn in chunks of samples from each run's own generator (noise_draws in sequence gives the same
stream as one draw), so a run's curve does not depend on the chunk size or on the batch it is in.
"""
from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass

import numpy as np
from scipy.stats import t as student_t

from hdd_common.jit import jit, jit_parallel, prange, set_threads
from hdd_common.saturation import sat
from hdd_controller_pkg.kernels import (O_NN, O_QD, O_QD_DDOT, O_QD_DOT, O_U, O_U_RAW, O_W_NORM, OUTPUT_FIELDS,
                                        control_update_rows)
from hdd_plant_pkg.disturbances import noise_draws, noise_generator
from hdd_plant_pkg.kernels import (M_Q, M_Y, MEASUREMENT_FIELDS, P_FC, P_FS_FC, P_INV_M, P_INV_VS, P_RIPPLE_AMP, P_RIPPLE_K,
                                   P_S0, P_S1, P_S2, P_SUBSTEPS, P_TE, P_U_MAX, PLANT_WORK, plant_advance_batch,
                                   plant_measure_batch)
from hdd_plant_pkg.lugre import friction_ripple_factor, lugre_rates, lugre_steady_force
from hdd_plant_pkg.factory import make_plant
from hdd_tools.engine.loop import RUN_BLOCK
from hdd_tools.engine.packing import RunValues, pack_runs

# Per-period accumulators (layout A_*): sum of e^2, peak |e|, the weights' norm at the period's last sample,
# peak |F_hat|, sum of u^2 (u = the applied command).
A_SUM_SQ, A_PEAK, A_W_NORM, A_F_HAT_PEAK, A_U_SUM_SQ = range(5)
ACCUMULATORS = 5
CHUNK = 20_000  # samples of noise drawn at a time: (runs, CHUNK) doubles
FF_NONE, FF_STATIC, FF_DYNAMIC, FF_INVERSE = range(4)
FEEDFORWARDS = ("none", "static", "dynamic", "inverse")  # index = the code in ideal_ff


@jit_parallel
def learning_chunk(pp, ps, cp, cs, noise, k0: int, k1: int, period: int, ideal_ff, ff_z, acc,
                   diverged_at, block: int) -> None:
    """Samples [k0, k1) of every run (noise[:, k - k0] is sample k's), the per-period sums into acc (N, periods,
    ACCUMULATORS) at period k // period. pp (P, N), ps (S, N), cp (N, C), cs (N, X) as run_loop's, changed in
    place; ideal_ff (N,): the ideal friction feedforward of run i (FF_*), ff_z (N,) the bristle state of FF_DYNAMIC,
    changed in place. block: runs per thread's block (any value gives the same bits). A run whose measurement is not
    finite stops there: diverged_at[i] = k, its plant held at command 0 (as run_loop)."""
    n_runs = ps.shape[1]
    n_w = cs.shape[1]
    for b in prange((n_runs + block - 1) // block):
        lo = b * block
        hi = min(n_runs, lo + block)
        m = hi - lo
        bpp = np.ascontiguousarray(pp[:, lo:hi])
        bps = np.ascontiguousarray(ps[:, lo:hi])
        work = np.empty((PLANT_WORK, m))
        u = np.empty(m)
        meas = np.empty((m, 1, len(MEASUREMENT_FIELDS)))
        ctrl = np.empty((m, len(OUTPUT_FIELDS)))
        w_k = np.empty((m, n_w))
        bcp, bcs, bdiverged, bff, bacc = cp[lo:hi], cs[lo:hi], diverged_at[lo:hi], ideal_ff[lo:hi], acc[lo:hi]
        bz = ff_z[lo:hi]
        for k in range(k0, k1):
            plant_measure_batch(bpp, bps, noise[lo:hi, k - k0:k - k0 + 1], meas, 0, 0, m)
            for i in range(m):
                if bdiverged[i] < 0 and not math.isfinite(meas[i, 0, M_Y]):
                    bdiverged[i] = k
            control_update_rows(bcp, bcs, float(k), meas[:, 0, M_Y], ctrl, w_k, 0, m, bdiverged)
            p = k // period
            last = (k + 1) % period == 0
            for i in range(m):
                if bdiverged[i] >= 0:
                    u[i] = 0.0
                    continue
                mode = int(bff[i])
                if mode != FF_NONE:
                    vd = ctrl[i, O_QD_DOT]
                    if mode == FF_STATIC:
                        ff = lugre_steady_force(vd, bpp[P_S2, i], bpp[P_FC, i], bpp[P_FS_FC, i], bpp[P_INV_VS, i])
                    else:
                        ff = lugre_rates(vd, bz[i], bpp[P_S0, i], bpp[P_S1, i], bpp[P_S2, i], bpp[P_FC, i],
                                         bpp[P_FS_FC, i], bpp[P_INV_VS, i])[1]
                        h = bpp[P_TE, i] / bpp[P_SUBSTEPS, i]
                        for _ in range(int(bpp[P_SUBSTEPS, i])):
                            bz[i] = bz[i] + h * lugre_rates(vd, bz[i], bpp[P_S0, i], bpp[P_S1, i], bpp[P_S2, i],
                                                            bpp[P_FC, i], bpp[P_FS_FC, i], bpp[P_INV_VS, i])[0]
                    if bpp[P_RIPPLE_AMP, i] != 0.0:
                        ff = ff * friction_ripple_factor(ctrl[i, O_QD], bpp[P_RIPPLE_AMP, i], bpp[P_RIPPLE_K, i])
                    if mode == FF_INVERSE:
                        ff += ctrl[i, O_QD_DDOT] / bpp[P_INV_M, i]
                    u[i] = sat(ctrl[i, O_U_RAW] + ff, bpp[P_U_MAX, i])
                else:
                    u[i] = ctrl[i, O_U]
                e = ctrl[i, O_QD] - meas[i, 0, M_Q]
                bacc[i, p, A_SUM_SQ] += e * e
                bacc[i, p, A_PEAK] = max(bacc[i, p, A_PEAK], abs(e))
                bacc[i, p, A_F_HAT_PEAK] = max(bacc[i, p, A_F_HAT_PEAK], abs(ctrl[i, O_NN]))
                bacc[i, p, A_U_SUM_SQ] += u[i] * u[i]
                if last:
                    bacc[i, p, A_W_NORM] = ctrl[i, O_W_NORM]
            plant_advance_batch(bpp, bps, u, work, 0, m)
        ps[:, lo:hi] = bps


@dataclass(slots=True)
class LearningCurves:
    """Per-period metrics of N runs over P periods (rows = runs): RMS and peak |qd - q| [m], the weights' norm at
    each period's end, peak |F_hat| [V], RMS of the applied command [V]; diverged_at[i] = first sample with a
    non-finite measurement (-1: none; that period and later ones are NaN)."""

    rms: np.ndarray
    peak: np.ndarray
    weight_norm: np.ndarray
    f_hat_peak: np.ndarray
    u_rms: np.ndarray
    diverged_at: np.ndarray
    period_samples: int

    @property
    def periods(self) -> int:
        return self.rms.shape[1]


def simulate_learning(runs: Sequence[RunValues], periods: int, period_samples: int,
                      ideal_feedforward: Sequence[str] | None = None, workers: int = 1) -> LearningCurves:
    """Run every (plant values, controller values) of ``runs`` for ``periods`` x ``period_samples`` samples and
    return their learning curves. ``ideal_feedforward[i]``: run i's ideal friction feedforward, one of FEEDFORWARDS
    (default none). Runs are
    packed as the batch engine packs them (same validation, same restrictions: one sample time and NN size)."""
    if periods < 1 or period_samples < 1:
        raise ValueError(f"periods and period_samples must be >= 1, got {periods}, {period_samples}")
    n = periods * period_samples
    packed = pack_runs(runs, n)
    N = packed.num_runs
    if ideal_feedforward is not None and any(f not in FEEDFORWARDS for f in ideal_feedforward):
        raise ValueError(f"ideal_feedforward: each must be one of {', '.join(FEEDFORWARDS)}")
    ff = (np.zeros(N) if ideal_feedforward is None
          else np.array([float(FEEDFORWARDS.index(f)) for f in ideal_feedforward]))
    if ff.shape[0] != N:
        raise ValueError(f"ideal_feedforward has {ff.shape[0]} entries for {N} runs")
    generators = [noise_generator(seed) for seed in packed.noise_seed]
    acc = np.zeros((N, periods, ACCUMULATORS))
    diverged_at = np.full(N, -1, dtype=np.int64)
    ff_z = np.zeros(N)
    set_threads(int(workers))
    # run_loop's block, smaller when that spreads a small batch over every worker
    block = max(1, min(RUN_BLOCK, -(-N // int(workers))))
    for k0 in range(0, n, CHUNK):
        k1 = min(n, k0 + CHUNK)
        noise = np.zeros((N, k1 - k0))
        for i, (std, rng) in enumerate(zip(packed.noise_std.tolist(), generators)):
            if std != 0.0:
                noise[i] = noise_draws(rng, std, k1 - k0)
        learning_chunk(packed.plant_parameters, packed.plant_state, packed.controller_parameters,
                       packed.controller_state, noise, k0, k1, period_samples, ff, ff_z, acc, diverged_at, block)
    curves = LearningCurves(np.sqrt(acc[:, :, A_SUM_SQ] / period_samples), acc[:, :, A_PEAK].copy(),
                            acc[:, :, A_W_NORM].copy(), acc[:, :, A_F_HAT_PEAK].copy(),
                            np.sqrt(acc[:, :, A_U_SUM_SQ] / period_samples), diverged_at, period_samples)
    for i, k in enumerate(diverged_at.tolist()):
        if k >= 0:
            for field in (curves.rms, curves.peak, curves.weight_norm, curves.f_hat_peak, curves.u_rms):
                field[i, k // period_samples:] = np.nan
    return curves


@jit
def _period_sums(e, period: int, sum_sq, peak) -> None:
    """Per period p: sum of e^2 (left to right, as the loop's accumulator) and peak |e| of the rows of e (R, n)."""
    for r in range(e.shape[0]):
        for p in range(sum_sq.shape[1]):
            s = 0.0
            m = 0.0
            for j in range(p * period, (p + 1) * period):
                s += e[r, j] * e[r, j]
                m = max(m, abs(e[r, j]))
            sum_sq[r, p] = s
            peak[r, p] = m


def period_metrics(error: np.ndarray, period_samples: int) -> tuple[np.ndarray, np.ndarray]:
    """(RMS, peak |error|) of each whole period of a recorded error series, (n,) or (runs, n): the definitions the
    loop's accumulators compute, summed in the same order (a trailing partial period is dropped)."""
    e = np.atleast_2d(np.asarray(error, dtype=float))
    periods = e.shape[1] // period_samples
    sum_sq = np.zeros((e.shape[0], periods))
    peak = np.zeros((e.shape[0], periods))
    _period_sums(np.ascontiguousarray(e), int(period_samples), sum_sq, peak)
    rms = np.sqrt(sum_sq / period_samples)
    if np.ndim(error) == 1:
        return rms[0], peak[0]
    return rms, peak


def mean_interval(values: np.ndarray, axis: int = 0, level: float = 0.95) -> tuple[np.ndarray, np.ndarray]:
    """(mean, half-width of the two-sided Student-t confidence interval of the mean) over ``axis`` (the seeds).
    One sample: half-width NaN."""
    v = np.asarray(values, dtype=float)
    n = v.shape[axis]
    mean = np.mean(v, axis=axis)
    if n < 2:
        return mean, np.full_like(mean, np.nan)
    half = student_t.ppf(0.5 + level / 2.0, n - 1) * np.std(v, axis=axis, ddof=1) / math.sqrt(n)
    return mean, half


def static_feedforward_force(plant_values: Mapping[str, object], qd: float, qd_dot: float) -> float:
    """FF_STATIC's force [V] at (qd, qd') for the plant of ``plant_values`` (for tests and the report)."""
    plant = make_plant(plant_values)
    pp = plant.parameters
    ff = lugre_steady_force(qd_dot, pp[P_S2], pp[P_FC], pp[P_FS_FC], pp[P_INV_VS])
    return ff * friction_ripple_factor(qd, pp[P_RIPPLE_AMP], pp[P_RIPPLE_K]) if pp[P_RIPPLE_AMP] != 0.0 else ff
