"""Figures like the paper's Figs 5-13, made for a servo engineer: displacement vs reference (with the settling band
and the settling / overshoot markers on step runs), the error (PES) e1, the control input, and the NN weights with
their norm. A diverging run is marked UNSTABLE and clipped out of the axis limits, so that the others stay
readable; a run that saturates says for how much of the time.

Input: one :class:`Trace` per run (the bag's series from :func:`hdd_tools.bag.read_series` and the run's score
from the scorer, whose settling time and overshoot the markers show; nothing is recomputed here).
"""

from __future__ import annotations

import math
import os
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any

import matplotlib

matplotlib.use("Agg")  # files only; no display on CI or the simulation host
import matplotlib.pyplot as plt
import numpy as np

from hdd_tools.bag.cdr import Columns

Series = Mapping[str, Columns]
_COLOURS = {("pd", "paper"): "tab:blue", ("rise_nn", "paper"): "tab:red", ("rise_nn", "anti_windup"): "tab:green",
            ("rise_nn", "nn_off"): "tab:orange"}
_NAMES = {"pd": "PD", "rise_nn": "RISE-NN"}
_CONFIG_NAMES = {"paper": "", "anti_windup": ", anti-windup", "nn_off": ", NN off"}
UNSTABLE_FACTOR = 5.0  # a run whose late error exceeds 5x the reference's size is drawn as unstable
BAND = 0.05


@dataclass
class Trace:
    """One run to draw: controller type, study configuration, its bag series and (optionally) its score."""

    controller: str
    configuration: str
    series: Series
    score: Mapping[str, Any] = field(default_factory=dict)

    @property
    def label(self) -> str:
        return _NAMES.get(self.controller, self.controller) + _CONFIG_NAMES.get(self.configuration,
                                                                                f" {self.configuration}")

    @property
    def colour(self) -> str | None:
        return _COLOURS.get((self.controller, self.configuration))


def _by_field(series: Series, name: str) -> Columns | None:
    """The first topic whose columns include ``name`` (topic names do not matter)."""
    return next((cols for cols in series.values() if name in cols), None)


def _scale(qd: np.ndarray) -> float:
    """Size of the reference [m] (step height or sine amplitude); 1 um if zero."""
    return float(np.max(np.abs(qd))) or 1e-6


def is_unstable(e1: np.ndarray, qd: np.ndarray) -> bool:
    """Not finite, or the error over the last quarter exceeds UNSTABLE_FACTOR x the reference's size."""
    if not np.all(np.isfinite(e1)):
        return True
    late = e1[3 * e1.size // 4:]
    return bool(late.size and np.max(np.abs(late)) > UNSTABLE_FACTOR * _scale(qd))


def saturated_fraction(u: np.ndarray, u_max: float | None) -> float:
    """Fraction of samples with |u| at the limit (the command's own maximum when u_max is unknown)."""
    limit = u_max if u_max else float(np.max(np.abs(u))) if u.size else 0.0
    return float(np.mean(np.abs(u) >= limit * (1 - 1e-9))) if u.size and limit > 0 else 0.0


def _limits(values: Sequence[np.ndarray], pad: float = 0.15) -> tuple[float, float] | None:
    finite = [v[np.isfinite(v)] for v in values if v.size]
    finite = [v for v in finite if v.size]
    if not finite:
        return None
    lo, hi = min(float(v.min()) for v in finite), max(float(v.max()) for v in finite)
    span = (hi - lo) or abs(hi) or 1.0
    return lo - pad * span, hi + pad * span


def plot_scenario(traces: Sequence[Trace], out_png: str | os.PathLike[str], title: str, step: bool = True,
                  u_max: float | None = None) -> tuple[float, float]:
    """Write a PNG: displacement + reference [um] (band and markers on a step), error e1 [um], u [V], NN weights
    and |W| (when a run has weights), against t [ms]. Returns the displacement axis' limits [um]."""
    states = [(tr, _by_field(tr.series, "e1")) for tr in traces]
    states = [(tr, cs) for tr, cs in states if cs is not None]
    has_weights = any(cs["weights"].size for _tr, cs in states)
    rows = 4 if has_weights else 3
    fig, axes = plt.subplots(rows, 1, figsize=(9, 2.3 * rows + 0.6), sharex=True)
    ax_y, ax_e, ax_u = axes[0], axes[1], axes[2]
    kept_y, kept_e, kept_w, unstable = [], [], [], []
    for i, (tr, cs) in enumerate(states):
        t_ms, qd, y, e1, u = cs["t"] * 1e3, cs["qd"], cs["y"], cs["e1"], cs["u"]
        if i == 0:
            ax_y.plot(t_ms, qd * 1e6, "k--", lw=1, label="reference $q_d$")
            kept_y.append(qd * 1e6)
        bad = is_unstable(e1, qd)
        sat = saturated_fraction(u, u_max)
        notes = []
        if bad:
            peak = float(np.nanmax(np.abs(e1[np.isfinite(e1)]))) * 1e6 if np.any(np.isfinite(e1)) else math.inf
            notes.append(f"UNSTABLE, |e1| up to {peak:.3g} um, clipped")
            unstable.append(tr.label)
        if sat > 0.01:
            notes.append(f"saturated {100 * sat:.0f} % of samples")
        label = tr.label + (f" ({'; '.join(notes)})" if notes else "")
        style = dict(color=tr.colour, lw=0.8 if bad else 1.2, ls="-.") if bad else dict(color=tr.colour, lw=1.2)
        ax_y.plot(t_ms, y * 1e6, label=label, **style)
        ax_e.plot(t_ms, e1 * 1e6, label=tr.label, **style)
        ax_u.plot(t_ms, u, label=tr.label, **style)
        if not bad:
            kept_y.append(y * 1e6)
            kept_e.append(e1 * 1e6)
        if step and not bad:
            _step_markers(ax_y, tr, cs, len(kept_e) - 1)
        if has_weights and cs["weights"].size and np.any(cs["weights"]):
            _weights(axes[3], tr, cs, t_ms, drawn=not bad)
            if not bad:
                kept_w.append(np.asarray(cs["weights"], dtype=float).ravel())
                kept_w.append(np.asarray(cs["weight_norm"], dtype=float))
    if step and states:
        qd = states[0][1]["qd"]
        target = float(qd[-1]) * 1e6
        ax_y.axhspan(target * (1 - BAND), target * (1 + BAND), color="0.85", alpha=0.6, lw=0,
                     label=f"settling band +-{100 * BAND:g} %")
    if not step and states:
        a = _scale(states[0][1]["qd"]) * 1e6
        ax_e.axhspan(-BAND * a, BAND * a, color="0.85", alpha=0.6, lw=0,
                     label=f"+-{100 * BAND:g} % of the amplitude (the sine 'settling' band)")
    for ax, kept in ((ax_y, kept_y), (ax_e, kept_e), *(((axes[3], kept_w),) if has_weights else ())):
        lim = _limits(kept)
        if lim is not None:
            ax.set_ylim(*lim)
    ax_y.set_ylabel("displacement y [um]")
    ax_e.set_ylabel("error (PES) e1 [um]")
    ax_u.set_ylabel("control input u [V]")
    axes[-1].set_xlabel("time [ms]")
    for ax in axes:
        ax.grid(True, alpha=0.3)
        if ax.get_legend_handles_labels()[0]:
            ax.legend(loc="best", fontsize=7)
    ax_y.set_title(title + (f"  --  UNSTABLE: {', '.join(unstable)} (clipped)" if unstable else ""),
                   fontsize=10, color="darkred" if unstable else "black")
    fig.tight_layout()
    fig.savefig(out_png, dpi=110)
    ylim = ax_y.get_ylim()
    plt.close(fig)
    return ylim


def _step_markers(ax: Any, tr: Trace, cs: Columns, slot: int) -> None:
    """Settling time (vertical line) and the overshoot peak (marker), with the scorer's values; with an output
    disturbance, the recovery time after it and the peak deviation instead of the settling time. ``slot``
    staggers the labels of several runs."""
    t_ms, y = cs["t"] * 1e3, cs["y"] * 1e6
    t_d = tr.score.get("disturbance_time_ms")
    disturbed = isinstance(t_d, float) and math.isfinite(t_d)
    y_text = 0.04 + 0.09 * max(slot, 0)
    if disturbed:
        end, name = tr.score.get("recovery_ms"), "recovery"
        start = t_d
    else:
        end, name = tr.score.get("settling_ms"), "$t_s$"
        start = 0.0
    if isinstance(end, float) and math.isfinite(end):
        ax.axvline(start + end, color=tr.colour, lw=0.8, ls=":")
        ax.text(start + end, y_text, f" {name} {end:.3g} ms", transform=ax.get_xaxis_transform(),
                color=tr.colour, fontsize=7, ha="left" if not disturbed else "right")
    overshoot = tr.score.get("overshoot_pct")
    before = t_ms < t_d if disturbed else np.ones(t_ms.shape, dtype=bool)
    if isinstance(overshoot, float) and math.isfinite(overshoot) and np.any(before):
        k = int(np.argmax(np.where(before, y, -np.inf)))
        ax.plot(t_ms[k], y[k], "v", color=tr.colour, ms=6)
        ax.annotate(f"OS {overshoot:.3g} %", (t_ms[k], y[k]), xytext=(4, 4 + 9 * max(slot, 0)),
                    textcoords="offset points", color=tr.colour, fontsize=7)
    peak = tr.score.get("disturbance_peak_pct")
    if disturbed and isinstance(peak, float) and math.isfinite(peak):
        ax.text(t_d, 1 - y_text, f"peak after impulse {peak:.3g} % ", transform=ax.get_xaxis_transform(),
                color=tr.colour, fontsize=7, ha="right", va="top")


def _weights(ax: Any, tr: Trace, cs: Columns, t_ms: np.ndarray, drawn: bool = True) -> None:
    """Each weight thin, their norm |W| thick, labelled with its final and largest value; an unstable run's
    weights are only named (their growth would hide the others)."""
    w = np.asarray(cs["weights"], dtype=float)
    norm = np.asarray(cs["weight_norm"], dtype=float) if "weight_norm" in cs else np.linalg.norm(w, axis=1)
    if not drawn:
        ax.plot([], [], color=tr.colour, lw=2.0, ls="-.",
                label=f"{tr.label}: not drawn (unstable run, |W| up to {np.nanmax(norm):.3g})")
        return
    ax.plot(t_ms, w, color=tr.colour, lw=0.5, alpha=0.6)
    ax.plot(t_ms, norm, color=tr.colour, lw=2.0,
            label=f"{tr.label} |W| (final {norm[-1]:.3g}, max {np.nanmax(norm):.3g}); thin: the "
                  f"{w.shape[1]} weights")
    ax.set_ylabel("NN weights W, |W|")
