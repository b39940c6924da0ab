"""run_metrics' scores of a recorded run in one streaming pass over its bag, in memory that does not grow with the
output signals: the ControllerState and PlantState topics are decoded chunk by chunk (hdd_tools.bag.series) and
only t, e1 and u are kept whole (three float64 arrays: the sums, RMS and 3 sigma need every sample, in numpy's
summation order).

The windows each score reads are score_windows'. The scores of the output and the head (settling, overshoot,
recovery, disturbance peak) depend on a few samples each: the first sample at or after the start of the band test, the last one outside the band and the one after
it (metrics.band_entry_time), or the sample with the largest value (the maxima). Each chunk leaves those
samples; at the end the metric functions of metrics.py run on them, so the formulas are the ones the record-based
scores use and the results are the same bits (tests/bag/test_streamed_scores.py compares them with run_metrics).
The band tests compare a sample with the band as metrics.settling_time does, ``~(|y - r| < beta |r - y0|)``.

A run whose stamps do not increase, or whose controller runs seeks, cannot be scored this way: ``stream_run_metrics``
returns None as soon as it sees one, and the scorer reads the records instead.
"""
from __future__ import annotations

import math
from collections.abc import Callable, Collection
from typing import Any

import numpy as np

from hdd_tools.analysis import metrics
from hdd_tools.analysis.score_windows import RunSetting, ScoreWindows, assemble_scores
from hdd_tools.analysis.seek_metrics import SEEK_MODES
from hdd_tools.bag import Bag
from hdd_tools.bag.series import iter_row_blocks

STREAMED_CONTROLLER_FIELDS = ("t", "e1", "u", "y", "controller_type")
STREAMED_PLANT_FIELDS = ("q", "w_out")


class BandEntry:
    """The samples deciding ``metrics.band_entry_time(t, err, tol, t0)``: the first sample with t >= t0, the last
    one outside the band and its successor (inside the band by definition, so its error is given as 0)."""

    def __init__(self, t0: float, tol: float) -> None:
        self.t0, self.tol = t0, tol
        self.first: tuple[int, float] | None = None
        self.last: tuple[int, float] | None = None

    def feed(self, row: int, t: np.ndarray, err: np.ndarray) -> None:
        after = np.flatnonzero(t >= self.t0)
        if after.size == 0:
            return
        if self.first is None:
            self.first = (row + int(after[0]), float(err[after[0]]))
        outside = after[~(np.abs(err[after]) < self.tol)]  # NaN samples count as outside
        if outside.size:
            self.last = (row + int(outside[-1]), float(err[outside[-1]]))

    def entry(self, t: np.ndarray) -> Callable[[float], float]:
        """ScoreWindows.settle_time's entry: this test's time (its own band)."""
        return lambda _tolerance: self.time(t)

    def time(self, t: np.ndarray) -> float:
        """band_entry_time over the deciding samples (``t``: every sample time of the run)."""
        samples = dict([s for s in (self.first, self.last) if s is not None])
        if self.last is not None and self.last[0] + 1 < t.size:
            samples[self.last[0] + 1] = 0.0
        rows = sorted(samples)
        return metrics.band_entry_time(t[rows], np.array([samples[r] for r in rows]), self.tol, self.t0)


class Peak:
    """The sample with the largest ``key`` (NaN keys ignored) among the selected samples of every chunk: what
    a maximum over all of them (metrics.max_abs, max_overshoot) depends on."""

    def __init__(self) -> None:
        self.values: list[float] = []

    def feed(self, values: np.ndarray, key: np.ndarray) -> None:
        if values.size == 0:
            return
        finite = ~np.isnan(key)
        self.values.append(float(values[np.argmax(np.where(finite, key, -np.inf))] if finite.any() else values[0]))

    def array(self) -> np.ndarray:
        return np.array(self.values, dtype=np.float64)


class _Scores:
    """The reductions of one run while its chunks stream by: the samples score_windows' windows name."""

    def __init__(self, setting: RunSetting, band: float, n: int, keep: Collection[str] = ()) -> None:
        self.setting, self.band = setting, band
        self.t, self.e1, self.u = np.empty(n), np.empty(n), np.empty(n)
        self.kept = {name: np.empty(n) for name in keep}
        self.windows: ScoreWindows | None = None
        self.last_output = self.last_head = math.nan
        self.settle: dict[float, BandEntry] = {}
        self.overshoot, self.disturbance_peak = Peak(), Peak()
        self.recovery: BandEntry | None = None
        self.first_mode: str | None = None
        self.sorted = True

    def feed(self, row: int, t: np.ndarray, e1: np.ndarray, u: np.ndarray, output: np.ndarray,
             head: np.ndarray) -> None:
        if t.size and self.sorted:
            before = self.t[row - 1] if row else -np.inf
            self.sorted = bool(t[0] >= before and np.all(t[1:] >= t[:-1]))
        stop = row + t.size
        self.t[row:stop], self.e1[row:stop], self.u[row:stop] = t, e1, u
        self.last_output, self.last_head = float(output[-1]), float(head[-1])
        start = 0
        if self.windows is None:
            # Every window starts at or after the step (the scorer streams no run disturbed before it).
            after = np.flatnonzero(t >= self.setting.step_time)
            if after.size == 0:
                return
            start = int(after[0])
            self._start(float(output[start]), float(head[start]))
        self._feed_windows(row + start, t[start:], e1[start:], output[start:], head[start:])

    def _feed_windows(self, row: int, t: np.ndarray, e1: np.ndarray, output: np.ndarray, head: np.ndarray) -> None:
        s, w = self.setting, self.windows
        assert w is not None
        err = e1 if w.settle_on_e1 else output - s.target
        for test in self.settle.values():
            test.feed(row, t, err)
        start, before = s.overshoot_window
        chosen = (t >= start) & (t < before)
        signal = e1 if s.sine else output
        self.overshoot.feed(signal[chosen], w.overshoot_key(signal[chosen]))
        if self.recovery is not None:
            self.recovery.feed(row, t, head - s.target)
            hit = t >= s.disturbance_time
            self.disturbance_peak.feed(head[hit], np.abs(head[hit] - s.target))

    def _start(self, y0: float, head0: float) -> None:
        s = self.setting
        w = self.windows = ScoreWindows(s, self.band, y0, head0)
        self.settle = {b: BandEntry(s.step_time, w.settle_tolerance(b)) for b in w.bands}
        if s.disturbed:
            self.recovery = BandEntry(s.disturbance_time, w.recovery_tolerance)

    def result(self, energy_window: tuple[float, float] | None) -> dict[str, Any]:
        """run_metrics' keys, in its order."""
        t = self.t
        if self.windows is None:  # no sample at or after the step: as run_metrics with i0 = n
            self._start(self.last_output, self.last_head)
        w = self.windows
        assert w is not None
        settle: dict[float, float] = {}
        overshoot = recovery = math.nan
        if w.settles:
            settle = {b: w.settle_time(b, test.entry(t)) for b, test in self.settle.items()}
            overshoot = w.overshoot(self.overshoot.array())
        if self.recovery is not None:
            recovery = self.recovery.time(t)
        window = energy_window or (float(t[0]), float(t[-1]))
        return assemble_scores(w, settle, overshoot, recovery, self.disturbance_peak.array(),
                               metrics.max_abs(self.u), metrics.energy(self.u[_rows(t, window)]), window,
                               metrics.rms(self.e1), metrics.peak_error(self.e1),
                               lambda pes: metrics.pes_3sigma(self.e1[_rows(t, pes)]), float(t[-1]))


def _rows(t: np.ndarray, window: tuple[float, float]) -> slice:
    """metrics.window_mask(t, window) of non-decreasing ``t`` as the slice of the same samples (a view, no copy)."""
    return slice(int(np.searchsorted(t, window[0], side="left")), int(np.searchsorted(t, window[1], side="right")))


def stream_run_metrics(bag: Bag, controller_topic: str, plant_topic: str | None, setting: RunSetting,
                       band: float = 0.05, energy_window: tuple[float, float] | None = None,
                       keep: Collection[str] = ()) -> tuple[dict[str, Any], int, str, dict[str, np.ndarray]] | None:
    """``(run_metrics' scores, samples, the first sample's controller_type, columns)`` of the run recorded in
    ``bag``, in one pass over it (``plant_topic``: its PlantState topic when it holds one message per sample, else
    None: the output is then the measured y). ``keep``: ControllerState columns to return whole (with ``t``, in
    ``columns``), e.g. y and qd for the PES. None when the run cannot be scored so (the module docstring)."""
    n = bag.topics[controller_topic].count
    fields: dict[str, tuple[str, ...]] = {controller_topic: (*STREAMED_CONTROLLER_FIELDS, *keep)}
    if plant_topic is not None:
        fields[plant_topic] = STREAMED_PLANT_FIELDS
    scores = _Scores(setting, band, n, keep)
    rows = 0
    for row, block in iter_row_blocks(bag, fields):
        cs = block[controller_topic]
        if scores.first_mode is None:
            scores.first_mode = str(cs["controller_type"][0])
        if np.isin(cs["controller_type"], SEEK_MODES).any():
            return None
        if plant_topic is None:
            head = output = cs["y"]
        else:
            head = block[plant_topic]["q"]
            output = head + block[plant_topic]["w_out"]
        scores.feed(row, cs["t"], cs["e1"], cs["u"], output, head)
        for name, column in scores.kept.items():
            column[row:row + cs[name].size] = cs[name]
        if not scores.sorted:
            return None
        rows = row + cs["t"].size
    if rows != n or scores.first_mode is None:
        return None
    return scores.result(energy_window), n, scores.first_mode, {"t": scores.t, **scores.kept}
