"""Servo performance metrics on sampled signals (pure numpy, no ROS, no bag knowledge).

Conventions follow python-control's ``step_info``: a sample is *outside* a band when
``|y_k - target| >= tol`` and a settling-type time is taken at the first sample of the final
in-band stretch; NaN means "never settled within the record".
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import ArrayLike

__all__ = [
    "band_entry_time", "energy", "entry_time", "max_abs", "max_abs_rows", "max_overshoot", "peak_error",
    "pes_3sigma", "recovery_time", "rms", "settling_time", "window_mask",
]


def window_mask(t: ArrayLike, window: tuple[float, float] | None) -> np.ndarray:
    """Boolean mask of the samples with ``start <= t_k <= end`` (all samples when None)."""
    t = np.asarray(t, dtype=float)
    if window is None:
        return np.ones(t.shape, dtype=bool)
    start, end = window
    return (t >= start) & (t <= end)


def band_entry_time(t: ArrayLike, err: ArrayLike, tol: float, t0: float = 0.0) -> float:
    """Time, from ``t0``, after which ``|err|`` stays below ``tol``.

    .. math:: T = t_{k^*+1} - t_0,\\quad k^* = \\max\\{k : t_k \\ge t_0,\\ |e_k| \\ge tol\\}

    Returns 0 when no sample at or after ``t0`` is outside, NaN when the last sample is.
    """
    t = np.asarray(t, dtype=float)
    err = np.asarray(err, dtype=float)
    after = t >= t0
    ts, es = t[after], err[after]
    if ts.size == 0:
        return float("nan")
    outside = np.flatnonzero(~(np.abs(es) < tol))  # NaN samples count as outside
    settled = outside[-1] + 1 if outside.size else ts.size
    return float(entry_time(t0, tol, True, bool(outside.size), ts[settled] if settled < ts.size else math.nan))


def entry_time(t0: ArrayLike, tol: ArrayLike, any_after: ArrayLike, any_outside: ArrayLike,
               t_settled: ArrayLike) -> np.ndarray:
    """band_entry_time from the samples that decide it, elementwise over arrays: whether a sample is at or after
    ``t0``, whether one of those is outside the band, and the time of the sample after the last outside one
    (NaN: there is none, the last sample is outside)."""
    t_settled = np.asarray(t_settled, dtype=float)
    with np.errstate(invalid="ignore"):
        time = np.where(np.asarray(any_outside), t_settled - np.asarray(t0, dtype=float), 0.0)
    return np.where(np.asarray(any_after) & np.isfinite(np.asarray(tol, dtype=float)), time, math.nan)


def settling_time(
    t: ArrayLike,
    y: ArrayLike,
    target: float,
    band: float = 0.05,
    t0: float = 0.0,
    y_initial: float | None = None,
) -> float:
    """Settling time of a step response into ``band`` times the step size.

    .. math:: T_s = t_{k^*+1} - t_0,\\quad
              k^* = \\max\\{k : t_k \\ge t_0,\\ |y_k - r| \\ge \\beta\\,|r - y_0|\\}

    Parameters
    ----------
    t, y : sample times [s] and response.
    target : the step's final value r.
    band : relative half-width beta of the band (0.05 = 5 %, 0.02 = 2 %).
    t0 : step time; samples before it are ignored.
    y_initial : value y_0 before the step; default the first sample at or after ``t0``.

    Returns
    -------
    float : seconds; 0 if never outside, NaN if it never settles or the step size is zero.
    """
    t = np.asarray(t, dtype=float)
    y = np.asarray(y, dtype=float)
    if y_initial is None:
        after = np.flatnonzero(t >= t0)
        if after.size == 0:
            return float("nan")
        y_initial = float(y[after[0]])
    step = abs(target - y_initial)
    if step == 0:
        return float("nan")
    return band_entry_time(t, y - target, band * step, t0)


def max_overshoot(y: ArrayLike, y_initial: float, target: float) -> float:
    """Maximum overshoot in percent of the step size (0 when the response never passes r).

    .. math:: M_p = 100\\,\\max\\left(0, \\max_k \\frac{(y_k - r)\\,\\mathrm{sgn}(r - y_0)}
              {|r - y_0|}\\right)
    """
    y = np.asarray(y, dtype=float)
    step = target - y_initial
    if step == 0 or y.size == 0:
        return float("nan")
    return float(100.0 * max(0.0, np.nanmax((y - target) * np.sign(step)) / abs(step)))


def max_abs(u: ArrayLike) -> float:
    """Peak magnitude :math:`\\max_k |u_k|` (NaN for an empty signal)."""
    u = np.asarray(u, dtype=float)
    return float(np.nanmax(np.abs(u))) if u.size else float("nan")


def max_abs_rows(u: ArrayLike) -> np.ndarray:
    """max_abs of each row of a (rows, samples) array, samples >= 1."""
    return np.nanmax(np.abs(np.asarray(u, dtype=float)), axis=1)


def energy(
    u: ArrayLike, window: tuple[float, float] | None = None, t: ArrayLike | None = None
) -> float:
    """Control effort :math:`E = \\sum_{k \\in W} |u_k|` over the samples of ``window``.

    ``window`` is ``(start, end)`` in the units of ``t`` (both ends included); None sums all
    samples (then ``t`` is not needed).
    """
    u = np.asarray(u, dtype=float)
    if window is not None:
        if t is None:
            raise ValueError("energy: a window needs the sample times t")
        u = u[window_mask(t, window)]
    return float(np.sum(np.abs(u)))


def recovery_time(
    t: ArrayLike,
    y: ArrayLike,
    target: float,
    t_disturbance: float,
    band: float = 0.05,
    scale: float = 1.0,
) -> float:
    """Time from the disturbance until the response re-enters and stays in the band.

    .. math:: T_r = t_{k^*+1} - t_d,\\quad
              k^* = \\max\\{k : t_k \\ge t_d,\\ |y_k - r| \\ge \\beta\\,|s|\\}

    ``scale`` s sets the band's size (the scorer passes the step size). 0 when the response
    never leaves the band, NaN when it has not recovered by the end of the record.
    """
    y = np.asarray(y, dtype=float)
    return band_entry_time(t, y - target, band * abs(scale), t_disturbance)


def rms(e: ArrayLike) -> float:
    """Root mean square :math:`\\sqrt{\\frac{1}{N}\\sum_k e_k^2}` (NaN for an empty signal)."""
    e = np.asarray(e, dtype=float)
    return float(np.sqrt(np.mean(e**2))) if e.size else float("nan")


def peak_error(e: ArrayLike) -> float:
    """Peak tracking error :math:`\\max_k |e_k|`."""
    return max_abs(e)


def pes_3sigma(e: ArrayLike, t: ArrayLike | None = None,
               window: tuple[float, float] | None = None) -> float:
    """Three standard deviations of the position error signal over ``window``.

    .. math:: 3\\sigma = 3\\sqrt{\\frac{1}{N}\\sum_{k\\in W}(e_k - \\bar e)^2}

    Meant for the track-following part of a run, i.e. a window starting after settling.
    """
    e = np.asarray(e, dtype=float)
    if window is not None:
        if t is None:
            raise ValueError("pes_3sigma: a window needs the sample times t")
        e = e[window_mask(t, window)]
    return float(3.0 * np.std(e)) if e.size else float("nan")
