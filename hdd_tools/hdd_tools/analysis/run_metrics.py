"""The metrics of one run, from its series: the one extraction the scorer (from a bag) and the tuner (from the
engine's trajectories) share. Definitions in scorer.py's docstring; the windows each score uses are those of
score_windows, the formulas those of metrics.py."""
from __future__ import annotations

from typing import Any

import numpy as np

from hdd_tools.analysis import metrics
from hdd_tools.analysis.score_windows import RunSetting, ScoreWindows, assemble_scores

__all__ = ["RunSetting", "run_metrics"]


def run_metrics(setting: RunSetting, t: np.ndarray, e1: np.ndarray, u: np.ndarray, output: np.ndarray,
                head: np.ndarray, band: float = 0.05,
                energy_window: tuple[float, float] | None = None) -> dict[str, Any]:
    """settling (at ``band``, 5 %, 2 %), overshoot, [recovery, disturbance peak], max |u|, energy, RMS and peak
    error, PES 3-sigma. ``output``: the measured position without noise (q + w_out); ``head``: q."""
    i0 = min(int(np.searchsorted(t, setting.step_time)), t.size - 1)
    w = ScoreWindows(setting, band, float(output[i0]), float(head[i0]))
    target = setting.target
    settle: dict[float, float] = {}
    overshoot = float("nan")
    if w.settles:
        err = e1 if w.settle_on_e1 else output - target
        settle = {b: w.settle_time(b, lambda tol: metrics.band_entry_time(t, err, tol, setting.step_time))
                  for b in w.bands}
        start, before = setting.overshoot_window
        signal = e1 if setting.sine else output
        overshoot = w.overshoot(signal[(t >= start) & (t < before)])
    recovery = float("nan")
    hit = np.empty(0)
    if setting.disturbed:
        recovery = metrics.recovery_time(t, head, target, setting.disturbance_time, band, w.scale)
        hit = head[t >= setting.disturbance_time]
    window = energy_window or (float(t[0]), float(t[-1]))
    return assemble_scores(w, settle, overshoot, recovery, hit, metrics.max_abs(u), metrics.energy(u, window, t),
                           window, metrics.rms(e1), metrics.peak_error(e1),
                           lambda pes_window: metrics.pes_3sigma(e1, t, pes_window), float(t[-1]))
