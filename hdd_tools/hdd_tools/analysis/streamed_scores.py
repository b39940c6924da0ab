"""run_metrics' scores of a recorded run in one streaming pass over its bag, in memory that does not grow with the
output signals: the ControllerState and PlantState topics are decoded chunk by chunk (hdd_tools.bag.series) and
only t, e1 and u are kept whole (three float64 arrays: the sums, RMS and 3 sigma need every sample, in numpy's
summation order).

The scores of the output and the head (settling, overshoot, recovery, disturbance peak) depend on a few samples
each: the first sample at or after the start of the band test, the last one outside the band and the one after
it (metrics.band_entry_time), or the sample with the largest value (the maxima). Each chunk leaves those
samples; at the end the metric functions of metrics.py run on them, so the formulas are the ones the record-based
scores use and the results are the same bits (tests/bag/test_streamed_scores.py compares them with run_metrics).
The band tests compare a sample with the band as metrics.settling_time does, ``~(|y - r| < beta |r - y0|)``.

A run whose stamps do not increase, or whose controller runs seeks, cannot be scored this way: ``stream_run_metrics``
returns None as soon as it sees one, and the scorer reads the records instead.
"""
from __future__ import annotations

import math
from collections.abc import Collection
from typing import Any

import numpy as np

from hdd_tools.analysis import metrics
from hdd_tools.analysis.run_metrics import RunSetting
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
    """The reductions of one run while its chunks stream by."""

    def __init__(self, setting: RunSetting, band: float, n: int, keep: Collection[str] = ()) -> None:
        self.setting, self.band = setting, band
        self.t, self.e1, self.u = np.empty(n), np.empty(n), np.empty(n)
        self.kept = {name: np.empty(n) for name in keep}
        self.bands = (band, .05, .02)
        self.y0: float | None = None
        self.head0 = self.last_output = self.last_head = math.nan
        self.settle: dict[float, BandEntry] = {}
        self.overshoot, self.disturbance_peak = Peak(), Peak()
        self.recovery: BandEntry | None = None
        if setting.reference_type == "sine":
            self.settle = {b: BandEntry(setting.step_time, b * abs(setting.amplitude)) for b in self.bands}
        self.first_mode: str | None = None
        self.sorted = True

    def feed(self, row: int, t: np.ndarray, e1: np.ndarray, u: np.ndarray, output: np.ndarray,
             head: np.ndarray) -> None:
        s = self.setting
        if t.size and self.sorted:
            before = self.t[row - 1] if row else -np.inf
            self.sorted = bool(t[0] >= before and np.all(t[1:] >= t[:-1]))
        stop = row + t.size
        self.t[row:stop], self.e1[row:stop], self.u[row:stop] = t, e1, u
        self.last_output, self.last_head = float(output[-1]), float(head[-1])
        if self.y0 is None:
            after = np.flatnonzero(t >= s.step_time)
            if after.size:
                self.y0, self.head0 = float(output[after[0]]), float(head[after[0]])
                self._start_step_tests()
        target = s.target
        if s.reference_type == "sine":
            for test in self.settle.values():
                test.feed(row, t, e1)
            period = t >= s.step_time + (1.0 / s.frequency if s.frequency > 0 else 0.0)
            self.overshoot.feed(e1[period], np.abs(e1[period]))
        elif self.y0 is not None:
            for test in self.settle.values():
                test.feed(row, t, output - target)
            chosen = (t < s.disturbance_time if s.disturbed else np.ones(t.shape, dtype=bool)) & (t >= s.step_time)
            self.overshoot.feed(output[chosen], (output[chosen] - target) * np.sign(target - self.y0))
        if self.recovery is not None:  # a disturbed run, past its step (the disturbance comes after it)
            self.recovery.feed(row, t, head - target)
            hit = t >= s.disturbance_time
            self.disturbance_peak.feed(head[hit], np.abs(head[hit] - target))

    def _start_step_tests(self) -> None:
        s, y0 = self.setting, self.y0
        assert y0 is not None
        step = s.target - y0
        if s.reference_type != "sine":
            self.settle = {b: BandEntry(s.step_time, b * abs(s.target - y0)) for b in self.bands}
        if s.disturbed:
            scale = step if step != 0 else s.disturbance_amplitude
            self.recovery = BandEntry(s.disturbance_time, self.band * abs(scale))

    def result(self, energy_window: tuple[float, float] | None) -> dict[str, Any]:
        """run_metrics' keys, in its order."""
        s, t = self.setting, self.t
        out: dict[str, Any] = {}
        if self.y0 is None:  # no sample at or after the step: as run_metrics with i0 = n
            self.y0, self.head0 = self.last_output, self.last_head
            self._start_step_tests()
        y0, target = self.y0, s.target
        settle: dict[float, float] = {}
        if s.reference_type == "sine":
            settle = {b: test.time(t) for b, test in self.settle.items()}
            out["overshoot_pct"] = 100.0 * metrics.max_abs(self.overshoot.array()) / abs(s.amplitude)
        elif target != self.head0:
            settle = {b: (test.time(t) if abs(target - y0) != 0 else float("nan")) for b, test in self.settle.items()}
            out["overshoot_pct"] = metrics.max_overshoot(self.overshoot.array(), y0, target)
        if settle:
            out["settling_ms"] = settle[self.band] * 1e3
            out["settling_5pct_ms"] = settle[0.05] * 1e3
            out["settling_2pct_ms"] = settle[0.02] * 1e3
        if s.disturbed:
            step = target - y0
            scale = step if step != 0 else s.disturbance_amplitude
            assert self.recovery is not None
            out["recovery_ms"] = self.recovery.time(t) * 1e3
            dev = np.abs(self.disturbance_peak.array() - target)
            out["disturbance_peak_pct"] = 100.0 * metrics.max_abs(dev) / abs(scale)
            out["disturbance_time_ms"] = s.disturbance_time * 1e3
        window = energy_window or (float(t[0]), float(t[-1]))
        out["max_abs_u"] = metrics.max_abs(self.u)
        out["energy"] = metrics.energy(self.u[_rows(t, window)])
        out["energy_window_ms"] = [window[0] * 1e3, window[1] * 1e3]
        out["rms_error_um"] = metrics.rms(self.e1) * 1e6
        out["peak_error_um"] = metrics.peak_error(self.e1) * 1e6
        t_settled = s.step_time + settle.get(0.05, 0.0)
        pes_end = s.disturbance_time if s.disturbed else float(t[-1])
        if math.isfinite(t_settled) and t_settled < pes_end:
            out["pes_3sigma_um"] = metrics.pes_3sigma(self.e1[_rows(t, (t_settled, pes_end))]) * 1e6
            out["pes_window_ms"] = [t_settled * 1e3, pes_end * 1e3]
        else:
            out["pes_3sigma_um"] = float("nan")
        return out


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
