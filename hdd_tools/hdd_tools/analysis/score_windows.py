"""Which samples each score of a run uses, and how the scores are put together from them: the one definition that
every scoring path shares.

run_metrics reduces whole series, streamed_scores a bag chunk by chunk, online_scores the engine's accumulators
(hdd_tools.engine.online_metrics). Each finds the start of the step (the first sample at or after the step time:
y0 and the head's position there), builds :class:`ScoreWindows` from it, reduces the samples the windows name,
and hands the reductions to :func:`assemble_scores`, which applies the formulas of metrics.py and picks the keys.

The windows, with t_s the step time, t_d the disturbance time and r the target:

- settling (at each of ``bands``): the band test of metrics.band_entry_time from t_s, on ``output - r`` with the
  band b |r - y0| (a step), or on e1 with b |A| (a sine); none when the run follows a track (r is where the head
  starts: nothing steps);
- overshoot: the output's samples with t_s <= t < t_d (t_d only when disturbed) against the step (a step), or
  |e1| from t_s plus one period (a sine);
- recovery (disturbed runs): the band test from t_d on ``head - r``, band ``band`` |s| with s the step (or the
  disturbance's amplitude when the step is 0); the disturbance peak: |head - r| from t_d, in % of |s|;
- energy: sum |u| over the energy window (the whole run by default); RMS and peak over every sample;
- PES 3 sigma: e1 from the end of the 5 % settling (t_s when nothing settles) to t_d (disturbed) or the end.
"""
from __future__ import annotations

import math
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np

from hdd_tools.analysis import metrics

PES_BAND = 0.05
"""The band whose settling starts the PES window."""


@dataclass(frozen=True, slots=True)
class RunSetting:
    """What the metrics need to know of a run: its reference and its output disturbance."""

    reference_type: str = "step"
    step_time: float = 0.0
    target: float = 1e-6
    amplitude: float = 2e-6
    frequency: float = 0.0
    disturbance_amplitude: float = 0.0
    disturbance_time: float = float("nan")

    @classmethod
    def of(cls, controller: Mapping[str, Any], plant: Mapping[str, Any]) -> RunSetting:
        """From a run's flat controller and plant parameter values (RunConfig.controller / .plant)."""
        return cls(str(controller["reference.type"]), float(controller["reference.step_time"]),
                   float(controller["reference.target"]), float(controller["reference.amplitude"]),
                   float(controller["reference.frequency"]), float(plant["output_disturbance.amplitude"]),
                   float(plant["output_disturbance.time"]))

    @property
    def disturbed(self) -> bool:
        return self.disturbance_amplitude != 0.0 and math.isfinite(self.disturbance_time)

    @property
    def sine(self) -> bool:
        return self.reference_type == "sine"

    @property
    def overshoot_window(self) -> tuple[float, float]:
        """[start, before) of the overshoot's samples (module docstring)."""
        if self.sine:
            return self.step_time + (1.0 / self.frequency if self.frequency > 0 else 0.0), math.inf
        return self.step_time, (self.disturbance_time if self.disturbed else math.inf)


@dataclass(frozen=True, slots=True)
class ScoreWindows:
    """The windows of one run, once its step's start is known: y0 (the output) and head0 (the head) at the first
    sample at or after the step time (the last sample when there is none)."""

    setting: RunSetting
    band: float
    y0: float
    head0: float

    @property
    def bands(self) -> tuple[float, float, float]:
        return (self.band, 0.05, 0.02)

    @property
    def settles(self) -> bool:
        """Whether the run has settling and overshoot scores (a sine, or a step that moves the head)."""
        return self.setting.sine or self.setting.target != self.head0

    @property
    def settle_on_e1(self) -> bool:
        """The settling band tests e1 (a sine), else output - target."""
        return self.setting.sine

    def settle_tolerance(self, band: float) -> float:
        s = self.setting
        return band * abs(s.amplitude) if s.sine else band * abs(s.target - self.y0)

    @property
    def step(self) -> float:
        return self.setting.target - self.y0

    @property
    def scale(self) -> float:
        """What the recovery band and the disturbance peak are relative to."""
        return self.step if self.step != 0 else self.setting.disturbance_amplitude

    @property
    def recovery_tolerance(self) -> float:
        return self.band * abs(self.scale)

    def settle_time(self, band: float, entry: Callable[[float], float]) -> float:
        """The settling time at ``band`` from ``entry(tolerance)`` (band_entry_time of the band's test): as
        metrics.settling_time, NaN for a step of zero."""
        if not self.setting.sine and self.step == 0:
            return math.nan
        return entry(self.settle_tolerance(band))

    def overshoot(self, samples: np.ndarray) -> float:
        """The overshoot score of the overshoot window's samples (or of those deciding their maximum)."""
        if self.setting.sine:
            return 100.0 * metrics.max_abs(samples) / abs(self.setting.amplitude)
        return metrics.max_overshoot(samples, self.y0, self.setting.target)

    def overshoot_key(self, samples: np.ndarray) -> np.ndarray:
        """What the overshoot maximises over its samples (NaN: ignored)."""
        if self.setting.sine:
            return np.abs(samples)
        return (samples - self.setting.target) * np.sign(self.step)

    def pes_window(self, settle: Mapping[float, float], t_last: float) -> tuple[float, float] | None:
        """[start, end] of the PES 3 sigma's samples, None when empty or never settled."""
        s = self.setting
        t_settled = s.step_time + settle.get(PES_BAND, 0.0)
        end = s.disturbance_time if s.disturbed else t_last
        return (t_settled, end) if math.isfinite(t_settled) and t_settled < end else None


def _ms(seconds: float) -> float:
    return seconds * 1e3


def assemble_scores(w: ScoreWindows, settle: Mapping[float, float], overshoot: float, recovery: float,
                    disturbance_samples: np.ndarray, max_abs_u: float, energy: float,
                    energy_window: tuple[float, float], rms: float, peak_error: float,
                    pes_3sigma: Callable[[tuple[float, float]], float], t_last: float) -> dict[str, Any]:
    """run_metrics' keys, in its order, from a path's reductions: ``settle`` {band: s} (empty unless w.settles),
    ``overshoot`` (w.overshoot of its samples), ``recovery`` [s] and the head's samples deciding the disturbance
    peak (read only for disturbed runs), ``pes_3sigma(window)`` over w.pes_window."""
    s = w.setting
    out: dict[str, Any] = {}
    if w.settles:
        out["overshoot_pct"] = overshoot
        out["settling_ms"] = _ms(settle[w.band])
        out["settling_5pct_ms"] = _ms(settle[0.05])
        out["settling_2pct_ms"] = _ms(settle[0.02])
    if s.disturbed:
        # The impulse is added to the measurement only (y = q + w_out): recovery and peak are those of the
        # head itself, q, which the controller pushes away while it reacts to the measured jump.
        out["recovery_ms"] = _ms(recovery)
        dev = np.abs(disturbance_samples - s.target)
        out["disturbance_peak_pct"] = 100.0 * metrics.max_abs(dev) / abs(w.scale)
        out["disturbance_time_ms"] = _ms(s.disturbance_time)
    out["max_abs_u"] = max_abs_u
    out["energy"] = energy
    out["energy_window_ms"] = [_ms(energy_window[0]), _ms(energy_window[1])]
    out["rms_error_um"] = rms * 1e6
    out["peak_error_um"] = peak_error * 1e6
    window = w.pes_window(settle, t_last)
    if window is not None:
        out["pes_3sigma_um"] = pes_3sigma(window) * 1e6
        out["pes_window_ms"] = [_ms(window[0]), _ms(window[1])]
    else:
        out["pes_3sigma_um"] = float("nan")
    return out
