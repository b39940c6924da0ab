"""Online score accumulators of LuGre runs: what a run's scores need of its samples, gathered window by window
while the batch steps, no trajectory kept.

The loop (engine.loop.run_loop with a record_offset) records a short window of samples of every run; accumulate
then reduces the window into per-run accumulators of three kinds, each a slot whose samples and signal the caller
chooses (analysis.online_scores, from analysis.score_windows):

- a band test (metrics.band_entry_time): from sample ``band_from``, the first sample's error and the last one
  outside the band ``~(|x - offset| < tol)`` (NaN is outside), with its error: the samples that decide the time;
- a peak: over samples [peak_from, peak_to), the sample with the largest key (x - offset) * gain, or |x - offset|
  with ``peak_abs``; NaN keys are skipped, as numpy's nanmax skips them, and counted (a max that propagates NaN);
- sums: |u| over the energy window (Neumaier-compensated), e1^2 over the run, the saturated samples, whether
  every q, u and e1 is finite, and two Welford means and variances of e1 up to sample ``pes_to``: one from the
  step's sample, one restarted after each sample outside the PES band test (slot ``pes_test``), whose first
  sample is held apart (``pes_first``) for the caller to include or not, as the window's start time decides.

A run that diverged at sample d (diverged_at) reads as its records would after Records.mark_diverged: the
controller's fields NaN from d on, the plant's from d + 1.

Signals (``SIGNAL_*``): e1, the output q + w_out, the head q, u, the weights' norm.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from hdd_common.jit import jit_inline, jit_parallel, prange

ONLINE_FIELDS = ("q", "w_out", "e1", "u", "saturated", "weight_norm")
"""The fields the loop records for the accumulators, in the records' order (F_* below)."""
F_Q, F_W_OUT, F_E1, F_U, F_SATURATED, F_WEIGHT_NORM = range(len(ONLINE_FIELDS))
PLANT_FIELDS = 2  # q and w_out come from the plant's measurement row, the others from the controller's
SIGNAL_E1, SIGNAL_OUTPUT, SIGNAL_HEAD, SIGNAL_U, SIGNAL_WEIGHT_NORM = range(5)


@dataclass(slots=True)
class OnlineAccumulators:
    """Per-run (rows) slot parameters and accumulators; see the module docstring. Indices are sample numbers k."""

    band_from: np.ndarray  # (N, B) int
    band_tol: np.ndarray  # (N, B)
    band_offset: np.ndarray  # (N, B)
    band_signal: np.ndarray  # (N, B) int
    band_first: np.ndarray  # (N, B) int, -1: none yet
    band_first_err: np.ndarray  # (N, B)
    band_last: np.ndarray  # (N, B) int, -1: never outside
    band_last_err: np.ndarray  # (N, B)
    peak_from: np.ndarray  # (N, P) int
    peak_to: np.ndarray  # (N, P) int
    peak_offset: np.ndarray  # (N, P)
    peak_gain: np.ndarray  # (N, P)
    peak_signal: np.ndarray  # (N, P) int
    peak_abs: np.ndarray  # (N, P) bool
    peak_value: np.ndarray  # (N, P): the deciding sample's x (NaN: none)
    peak_key: np.ndarray  # (N, P)
    peak_state: np.ndarray  # (N, P) int: 0 no sample, 1 only NaN keys, 2 a key found
    peak_nan: np.ndarray  # (N, P) bool: a NaN key was seen
    energy_from: np.ndarray  # (N,) int, inclusive
    energy_to: np.ndarray  # (N,) int, inclusive
    pes_from: np.ndarray  # (N,) int: the step's sample
    pes_to: np.ndarray  # (N,) int, inclusive
    pes_test: int
    sums: np.ndarray  # (N, S_*)
    pes_first: np.ndarray  # (N,) int: the restarted window's first sample (-1: none yet)
    pes_first_value: np.ndarray  # (N,)
    finite: np.ndarray  # (N,) bool

    @classmethod
    def allocate(cls, runs: int, bands: int, peaks: int, pes_test: int) -> OnlineAccumulators:
        """Accumulators with every slot empty; the caller sets the parameters (band_*, peak_*, energy_*, pes_*)
        of a run before its first sample in a band test's or peak's range is accumulated."""
        b, p = bands, peaks
        none = np.full((runs, b), -1, dtype=np.int64)
        return cls(np.zeros((runs, b), dtype=np.int64), np.full((runs, b), np.nan), np.zeros((runs, b)),
                   np.zeros((runs, b), dtype=np.int64), none, np.full((runs, b), np.nan), none.copy(),
                   np.full((runs, b), np.nan), np.zeros((runs, p), dtype=np.int64),
                   np.zeros((runs, p), dtype=np.int64), np.zeros((runs, p)), np.ones((runs, p)),
                   np.zeros((runs, p), dtype=np.int64), np.zeros((runs, p), dtype=np.bool_),
                   np.full((runs, p), np.nan), np.full((runs, p), -np.inf), np.zeros((runs, p), dtype=np.int64),
                   np.zeros((runs, p), dtype=np.bool_), np.zeros(runs, dtype=np.int64),
                   np.full(runs, -1, dtype=np.int64), np.zeros(runs, dtype=np.int64),
                   np.full(runs, -1, dtype=np.int64), int(pes_test), np.zeros((runs, SUMS)),
                   np.full(runs, -1, dtype=np.int64), np.full(runs, np.nan), np.ones(runs, dtype=np.bool_))

    def arguments(self) -> tuple:
        """accumulate's arguments after (selected, k0, k1, diverged_at)."""
        return (self.band_from, self.band_tol, self.band_offset, self.band_signal, self.band_first,
                self.band_first_err, self.band_last, self.band_last_err, self.peak_from, self.peak_to,
                self.peak_offset, self.peak_gain, self.peak_signal, self.peak_abs, self.peak_value, self.peak_key,
                self.peak_state, self.peak_nan, self.energy_from, self.energy_to, self.pes_from, self.pes_to,
                self.pes_test, self.sums, self.pes_first, self.pes_first_value, self.finite)


# The sums (columns of OnlineAccumulators.sums): |u| and its compensation, e1^2 and its compensation, saturated
# samples, then the Welford count, mean and M2 of e1 from the step (FROM_STEP) and restarted (RESTARTED).
S_ENERGY, S_ENERGY_C, S_SQUARE, S_SQUARE_C, S_SATURATED = range(5)
S_STEP_N, S_STEP_MEAN, S_STEP_M2, S_RESTART_N, S_RESTART_MEAN, S_RESTART_M2 = range(5, 11)
SUMS = 11


@jit_parallel
def accumulate(selected, k0: int, k1: int, diverged_at, band_from, band_tol, band_offset, band_signal, band_first,
               band_first_err, band_last, band_last_err, peak_from, peak_to, peak_offset, peak_gain, peak_signal,
               peak_abs, peak_value, peak_key, peak_state, peak_nan, energy_from, energy_to, pes_from, pes_to,
               pes_test: int, sums, pes_first, pes_first_value, finite) -> None:
    """Samples [k0, k1) of every run, recorded at index k - k0 of selected (ONLINE_FIELDS, N, >= k1 - k0), into
    the accumulators (changed in place)."""
    for i in prange(selected.shape[1]):
        sig = np.empty(5)
        d = diverged_at[i]
        for k in range(k0, k1):
            r = k - k0
            q, w_out = selected[F_Q, i, r], selected[F_W_OUT, i, r]
            e1, u = selected[F_E1, i, r], selected[F_U, i, r]
            saturated, weight_norm = selected[F_SATURATED, i, r], selected[F_WEIGHT_NORM, i, r]
            if d >= 0 and k >= d:  # as Records.mark_diverged leaves the records
                e1 = u = saturated = weight_norm = math.nan
                if k > d:
                    q = w_out = math.nan
            sig[SIGNAL_E1], sig[SIGNAL_OUTPUT], sig[SIGNAL_HEAD] = e1, q + w_out, q
            sig[SIGNAL_U], sig[SIGNAL_WEIGHT_NORM] = u, weight_norm
            if not (math.isfinite(q) and math.isfinite(u) and math.isfinite(e1)):
                finite[i] = False
            if saturated != 0.0:
                sums[i, S_SATURATED] += 1.0
            _neumaier(sums, i, S_SQUARE, e1 * e1)
            if energy_from[i] <= k <= energy_to[i]:
                _neumaier(sums, i, S_ENERGY, abs(u))
            for j in range(band_from.shape[1]):
                if k < band_from[i, j]:
                    continue
                err = sig[band_signal[i, j]] - band_offset[i, j]
                if band_first[i, j] < 0:
                    band_first[i, j], band_first_err[i, j] = k, err
                if not abs(err) < band_tol[i, j]:
                    band_last[i, j], band_last_err[i, j] = k, err
                    if j == pes_test:
                        sums[i, S_RESTART_N] = sums[i, S_RESTART_MEAN] = sums[i, S_RESTART_M2] = 0.0
                        pes_first[i] = k + 1
            for j in range(peak_from.shape[1]):
                if not peak_from[i, j] <= k < peak_to[i, j]:
                    continue
                x = sig[peak_signal[i, j]]
                key = abs(x - peak_offset[i, j]) if peak_abs[i, j] else (x - peak_offset[i, j]) * peak_gain[i, j]
                if math.isnan(key):
                    peak_nan[i, j] = True
                    if peak_state[i, j] == 0:
                        peak_state[i, j], peak_value[i, j] = 1, x
                elif peak_state[i, j] < 2 or key > peak_key[i, j]:
                    peak_state[i, j], peak_value[i, j], peak_key[i, j] = 2, x, key
            if pes_from[i] <= k <= pes_to[i]:
                _welford(sums, i, S_STEP_N, e1)
                if k == pes_first[i]:
                    pes_first_value[i] = e1
                elif pes_first[i] >= 0 and k > pes_first[i]:
                    _welford(sums, i, S_RESTART_N, e1)


@jit_inline
def _neumaier(sums, i: int, c: int, x: float) -> None:
    """sums[i, c] += x with the running compensation in sums[i, c + 1] (Neumaier's summation)."""
    s = sums[i, c]
    t = s + x
    if abs(s) >= abs(x):
        sums[i, c + 1] += (s - t) + x
    else:
        sums[i, c + 1] += (x - t) + s
    sums[i, c] = t


@jit_inline
def _welford(sums, i: int, c: int, x: float) -> None:
    """Add x to the Welford count, mean and M2 at sums[i, c:c + 3]."""
    n = sums[i, c] + 1.0
    delta = x - sums[i, c + 1]
    mean = sums[i, c + 1] + delta / n
    sums[i, c], sums[i, c + 1] = n, mean
    sums[i, c + 2] += delta * (x - mean)
