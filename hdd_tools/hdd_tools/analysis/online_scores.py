"""run_metrics' scores of LuGre batch runs without their trajectories: the batch steps window by window (a few
samples of every run recorded at a time) and engine.online_metrics reduces each window into the samples
score_windows' windows name, as streamed_scores reduces a bag's chunks.

Equal to run_metrics over the recorded run (tests/unit/test_online_scores.py): settling, overshoot, recovery,
the disturbance peak, max |u| and the peak error bit for bit (the same deciding samples, the same formulas of
metrics.py); the sums (energy, RMS, PES 3 sigma, and the tuner's mean |u|) to ONLINE_RTOL, since they are added
sample by sample (compensated, and Welford's for the variance) where numpy sums pairwise.

A batch whose disturbance comes before its step cannot be scored so (the recovery's band needs the step's
start): ``online_applies`` says which can.
"""
from __future__ import annotations

import math
import warnings
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from hdd_common.jit import set_threads
from hdd_tools.analysis import metrics
from hdd_tools.analysis.score_windows import PES_BAND, RunSetting, ScoreWindows, assemble_scores
from hdd_tools.engine import online_metrics as om
from hdd_tools.engine.benchmark_runs import is_benchmark
from hdd_tools.engine.loop import run_loop
from hdd_tools.engine.packing import RunValues, pack_runs
from hdd_tools.engine.records import Records

ONLINE_RTOL = 1e-12
"""Largest relative difference of an online sum score from run_metrics' (measured: a few 1e-16)."""
ONLINE_ROUNDED_SCORES = ("energy", "rms_error_um", "pes_3sigma_um")
"""The scores that are sums (equal to ONLINE_RTOL); the others are equal bit for bit."""
WINDOW_VALUES = 1 << 18
"""Samples x runs of one window's records (6 fields: 12 MB)."""

# Band test slots: the settling at each of ScoreWindows.bands, then the recovery.
B_RECOVERY = 3
BANDS = 4
# Peak slots.
P_OVERSHOOT, P_DISTURBANCE, P_U, P_E1, P_LATE_E1, P_WEIGHT_NORM = range(6)
PEAKS = 6


@dataclass(slots=True)
class OnlineRun:
    """One run's scores: run_metrics' ``metrics`` and what the tuner's cost reads besides."""

    metrics: dict[str, Any]
    finite: bool  # every q, u and e1 finite
    saturated_fraction: float
    mean_abs_u: float  # over the energy window's samples, per sample of the run
    late_error: float  # max |e1| over the last quarter of the samples
    max_weight_norm: float  # NaN when one is
    diverged_at: int


def online_applies(settings: Sequence[RunSetting]) -> bool:
    """Whether every run's windows start at or after its step (module docstring)."""
    return all(not s.disturbed or s.disturbance_time >= s.step_time for s in settings)


def _first(t: np.ndarray, time: float) -> int:
    """The first sample with t >= time (n when none): the start of a window of metrics.window_mask's kind."""
    return int(np.searchsorted(t, time, side="left"))


def simulate_scores(runs: Sequence[RunValues], settings: Sequence[RunSetting], band: float = 0.05,
                    energy_window: tuple[float, float] | None = None, workers: int = 1,
                    window: int | None = None) -> list[OnlineRun]:
    """Run every (plant values, controller values) of ``runs`` (the LuGre plant) as simulate_batch does and score
    run i with ``settings[i]`` as run_metrics scores its trajectory (output q + w_out, head q), recording only a
    window of ``window`` samples at a time (default: WINDOW_VALUES / runs)."""
    if runs and is_benchmark(runs[0][0]):
        raise ValueError("online scores: the LuGre plant only (the benchmark plant has its PES sums)")
    if not online_applies(settings):
        raise ValueError("online scores: a disturbance before the step (online_applies)")
    packed = pack_runs(runs, None)
    N, n = packed.num_runs, packed.num_samples
    if len(settings) != N:
        raise ValueError(f"{len(settings)} settings for {N} runs")
    t = np.arange(n) * packed.sample_time
    width = max(1, min(n, window or max(64, WINDOW_VALUES // max(1, N))))
    records = Records.allocate(N, width, packed.nn_size, False, om.ONLINE_FIELDS)
    acc = om.OnlineAccumulators.allocate(N, BANDS, PEAKS, pes_test=1)  # slot 1: the 5 % band (PES_BAND)
    starts = [_plan(acc, i, s, t, energy_window) for i, s in enumerate(settings)]
    windows: list[ScoreWindows | None] = [None] * N
    set_threads(int(workers))
    cs, noise = packed.controller_state, packed.noise()
    selected = records.selected
    for k0 in range(0, n, width):
        k1 = min(n, k0 + width)
        run_loop(packed.plant_parameters, packed.plant_state, packed.controller_parameters, cs, noise, k0, k1,
                 records.meas, records.ctrl, records.weights, False, records.diverged_at, selected, records.columns,
                 k0)
        for i, k in enumerate(starts):
            if k0 <= k < k1:
                windows[i] = _start(acc, i, settings[i], band, selected, k - k0, k, int(records.diverged_at[i]))
        om.accumulate(selected, k0, k1, records.diverged_at, *acc.arguments())
    for i, s in enumerate(settings):
        if windows[i] is None:  # no sample at or after the step: as run_metrics, the last one stands for it
            windows[i] = _start(acc, i, s, band, selected, (n - 1) - (n - 1) // width * width, n - 1,
                                int(records.diverged_at[i]))
    with warnings.catch_warnings():  # a diverged run's all-NaN maxima are NaN, as run_metrics gives them
        warnings.simplefilter("ignore", RuntimeWarning)
        times = _band_times(acc, t, settings)
        peaks = {slot: metrics.max_abs_rows(acc.peak_value[:, slot:slot + 1]) for slot in (P_U, P_E1, P_LATE_E1)}
        return [_finish(acc, i, w, t, energy_window, int(records.diverged_at[i]), times[i],
                        {slot: float(v[i]) for slot, v in peaks.items()})
                for i, w in enumerate(windows) if w is not None]


def _band_times(acc: om.OnlineAccumulators, t: np.ndarray, settings: Sequence[RunSetting]) -> np.ndarray:
    """band_entry_time of every run's band slots (N, BANDS), from the samples that decide them."""
    n = t.size
    t0 = np.array([[s.step_time] * B_RECOVERY + [s.disturbance_time] for s in settings]).reshape(-1, BANDS)
    after_last = acc.band_last + 1
    settled = (acc.band_last >= 0) & (after_last < n)
    t_settled = np.where(settled, t[np.clip(after_last, 0, max(0, n - 1))] if n else math.nan, math.nan)
    return metrics.entry_time(t0, acc.band_tol, acc.band_first >= 0, acc.band_last >= 0, t_settled)


def _plan(acc: om.OnlineAccumulators, i: int, s: RunSetting, t: np.ndarray,
          energy_window: tuple[float, float] | None) -> int:
    """The slots' sample ranges of run i (those known before it runs); returns its step's sample."""
    n = t.size
    i0 = _first(t, s.step_time)
    acc.band_from[i, :B_RECOVERY] = i0
    acc.band_from[i, B_RECOVERY] = _first(t, s.disturbance_time) if s.disturbed else n
    start, before = s.overshoot_window
    ranges = {P_OVERSHOOT: (max(i0, _first(t, start)), _first(t, before)),
              P_DISTURBANCE: ((_first(t, s.disturbance_time), n) if s.disturbed else (n, n)),
              P_U: (0, n), P_E1: (0, n), P_LATE_E1: (3 * n // 4, n), P_WEIGHT_NORM: (0, n)}
    for slot, (lo, hi) in ranges.items():
        acc.peak_from[i, slot], acc.peak_to[i, slot] = lo, hi
    for slot, signal in ((P_U, om.SIGNAL_U), (P_E1, om.SIGNAL_E1), (P_LATE_E1, om.SIGNAL_E1),
                         (P_WEIGHT_NORM, om.SIGNAL_WEIGHT_NORM)):
        acc.peak_signal[i, slot] = signal
        acc.peak_abs[i, slot] = slot != P_WEIGHT_NORM
    if n:
        first, last = energy_window or (float(t[0]), float(t[-1]))
        acc.energy_from[i] = _first(t, first)
        acc.energy_to[i] = int(np.searchsorted(t, last, side="right")) - 1
        acc.pes_from[i] = i0
        end = s.disturbance_time if s.disturbed else float(t[-1])
        acc.pes_to[i] = int(np.searchsorted(t, end, side="right")) - 1
    return i0


def _start(acc: om.OnlineAccumulators, i: int, s: RunSetting, band: float, selected: np.ndarray, r: int, k: int,
           diverged_at: int) -> ScoreWindows:
    """Run i's windows from its step's sample k (record r of the window; NaN after a divergence, as
    Records.mark_diverged leaves the records), and the slot parameters they set."""
    q, w_out = float(selected[om.F_Q, i, r]), float(selected[om.F_W_OUT, i, r])
    if 0 <= diverged_at < k:
        q = w_out = math.nan
    w = ScoreWindows(s, band, q + w_out, q)
    settle_signal = om.SIGNAL_E1 if w.settle_on_e1 else om.SIGNAL_OUTPUT
    for j, b in enumerate(w.bands):
        acc.band_tol[i, j] = w.settle_tolerance(b)
        acc.band_offset[i, j] = 0.0 if w.settle_on_e1 else s.target
        acc.band_signal[i, j] = settle_signal
    acc.band_tol[i, B_RECOVERY], acc.band_offset[i, B_RECOVERY] = w.recovery_tolerance, s.target
    acc.band_signal[i, B_RECOVERY] = om.SIGNAL_HEAD
    # The overshoot's key, ScoreWindows.overshoot_key: |e1| (a sine) or (output - r) sgn(step).
    acc.peak_signal[i, P_OVERSHOOT] = om.SIGNAL_E1 if s.sine else om.SIGNAL_OUTPUT
    acc.peak_abs[i, P_OVERSHOOT] = s.sine
    acc.peak_offset[i, P_OVERSHOOT] = 0.0 if s.sine else s.target
    acc.peak_gain[i, P_OVERSHOOT] = float(np.sign(w.step))
    acc.peak_signal[i, P_DISTURBANCE], acc.peak_abs[i, P_DISTURBANCE] = om.SIGNAL_HEAD, True
    acc.peak_offset[i, P_DISTURBANCE] = s.target
    return w


def _entry(time: float) -> Callable[[float], float]:
    """ScoreWindows.settle_time's entry of a band slot whose time is known (its band is the slot's)."""
    return lambda _tolerance: time


def _peak_samples(acc: om.OnlineAccumulators, i: int, slot: int) -> np.ndarray:
    """The sample deciding a peak slot's maximum (none: empty), what the metric over all its samples reads."""
    return np.empty(0) if acc.peak_state[i, slot] == 0 else np.array([acc.peak_value[i, slot]])


def _pes_3sigma(acc: om.OnlineAccumulators, i: int, window: tuple[float, float], t: np.ndarray,
                from_step: bool) -> float:
    """metrics.pes_3sigma over the PES window: the accumulator from the step when the window starts there, else
    the restarted one, with its first sample when the window's start time takes it."""
    sums = acc.sums[i]
    if from_step:
        count, mean, m2 = sums[om.S_STEP_N], sums[om.S_STEP_MEAN], sums[om.S_STEP_M2]
    else:
        count, mean, m2 = sums[om.S_RESTART_N], sums[om.S_RESTART_MEAN], sums[om.S_RESTART_M2]
        first = int(acc.pes_first[i])
        if 0 <= first <= acc.pes_to[i] and t[first] >= window[0]:
            x = float(acc.pes_first_value[i])
            count += 1.0
            delta = x - mean
            mean += delta / count
            m2 += delta * (x - mean)
    return float(3.0 * math.sqrt(m2 / count)) if count else math.nan


def _finish(acc: om.OnlineAccumulators, i: int, w: ScoreWindows, t: np.ndarray,
            energy_window: tuple[float, float] | None, diverged_at: int, times: np.ndarray,
            peaks: dict[int, float]) -> OnlineRun:
    """Run i's scores; ``times``: its band slots' times (_band_times), ``peaks``: max_abs of its |u|, |e1| and
    late |e1| slots."""
    s, n = w.setting, t.size
    settle: dict[float, float] = {}
    overshoot = recovery = math.nan
    if w.settles:
        settle = {b: w.settle_time(b, _entry(float(times[j]))) for j, b in enumerate(w.bands)}
        overshoot = w.overshoot(_peak_samples(acc, i, P_OVERSHOOT))
    if s.disturbed:
        recovery = float(times[B_RECOVERY])
    sums = acc.sums[i]
    energy = float(sums[om.S_ENERGY] + sums[om.S_ENERGY_C])
    window = energy_window or (float(t[0]), float(t[-1]))
    rms = float(np.sqrt((sums[om.S_SQUARE] + sums[om.S_SQUARE_C]) / n))
    from_step = settle.get(PES_BAND, 0.0) == 0.0
    scores = assemble_scores(w, settle, overshoot, recovery, _peak_samples(acc, i, P_DISTURBANCE),
                             peaks[P_U], energy, window, rms, peaks[P_E1],
                             lambda pes: _pes_3sigma(acc, i, pes, t, from_step), float(t[-1]))
    late = peaks[P_LATE_E1]
    weight = math.nan if acc.peak_nan[i, P_WEIGHT_NORM] else float(acc.peak_value[i, P_WEIGHT_NORM])
    return OnlineRun(scores, bool(acc.finite[i]), float(sums[om.S_SATURATED]) / n, energy / n, late, weight,
                     diverged_at)
