"""The metrics of one run, from its series: the one extraction the scorer (from a bag) and the tuner (from the
engine's trajectories) share. Definitions in scorer.py's docstring; the formulas are in metrics.py."""
from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np

from hdd_tools.analysis import metrics


def _ms(seconds: float) -> float:
    return seconds * 1e3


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


def run_metrics(setting: RunSetting, t: np.ndarray, e1: np.ndarray, u: np.ndarray, output: np.ndarray,
                head: np.ndarray, band: float = 0.05,
                energy_window: tuple[float, float] | None = None) -> dict[str, Any]:
    """settling (at ``band``, 5 %, 2 %), overshoot, [recovery, disturbance peak], max |u|, energy, RMS and peak
    error, PES 3-sigma. ``output``: the measured position without noise (q + w_out); ``head``: q."""
    out: dict[str, Any] = {}
    t_step, target = setting.step_time, setting.target
    t_d, disturbed = setting.disturbance_time, setting.disturbed
    i0 = int(np.searchsorted(t, t_step))
    y0 = float(output[min(i0, t.size - 1)])
    step = target - y0
    if setting.reference_type == "sine":
        amp, freq = setting.amplitude, setting.frequency
        settle = {b: metrics.band_entry_time(t, e1, b * abs(amp), t_step) for b in (band, .05, .02)}
        after_period = t >= t_step + (1.0 / freq if freq > 0 else 0.0)
        out["overshoot_pct"] = 100.0 * metrics.max_abs(e1[after_period]) / abs(amp)
    elif target == float(head[min(i0, t.size - 1)]):
        # Track following (the HDD benchmark's task): the reference is where the head starts, there is no step,
        # and settling and overshoot have no step to refer to. PES 3-sigma then covers the run from t_step.
        settle = {}
    else:
        settle = {b: metrics.settling_time(t, output, target, b, t_step, y0) for b in (band, .05, .02)}
        before = t < t_d if disturbed else np.ones(t.shape, dtype=bool)
        out["overshoot_pct"] = metrics.max_overshoot(output[before & (t >= t_step)], y0, target)
    if settle:
        out["settling_ms"] = _ms(settle[band])
        out["settling_5pct_ms"] = _ms(settle[0.05])
        out["settling_2pct_ms"] = _ms(settle[0.02])
    if disturbed:
        scale = step if step != 0 else setting.disturbance_amplitude
        # The impulse is added to the measurement only (y = q + w_out): recovery and peak are those of the
        # head itself, q, which the controller pushes away while it reacts to the measured jump.
        out["recovery_ms"] = _ms(metrics.recovery_time(t, head, target, t_d, band, scale))
        dev = np.abs(head[t >= t_d] - target)
        out["disturbance_peak_pct"] = 100.0 * metrics.max_abs(dev) / abs(scale)
        out["disturbance_time_ms"] = _ms(t_d)
    window = energy_window or (float(t[0]), float(t[-1]))
    out["max_abs_u"] = metrics.max_abs(u)
    out["energy"] = metrics.energy(u, window, t)
    out["energy_window_ms"] = [_ms(window[0]), _ms(window[1])]
    out["rms_error_um"] = metrics.rms(e1) * 1e6
    out["peak_error_um"] = metrics.peak_error(e1) * 1e6
    t_settled = t_step + settle.get(0.05, 0.0)
    pes_end = t_d if disturbed else float(t[-1])
    if math.isfinite(t_settled) and t_settled < pes_end:
        out["pes_3sigma_um"] = metrics.pes_3sigma(e1, t, (t_settled, pes_end)) * 1e6
        out["pes_window_ms"] = [_ms(t_settled), _ms(pes_end)]
    else:
        out["pes_3sigma_um"] = float("nan")
    return out
