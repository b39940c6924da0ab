"""Figures like the paper's Figs 5-13: displacement vs reference, control input, NN weights.

Input is what :func:`hdd_tools.bag.read_series` returns, keyed by controller name, e.g.
``{"pd": series_pd, "rise_nn": series_rise}``; PD and RISE-NN are overlaid on shared axes.
"""

from __future__ import annotations

import os
from typing import Mapping

import matplotlib

matplotlib.use("Agg")  # files only; no display on CI or the simulation host
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from hdd_tools.bag.cdr import Columns  # noqa: E402

Series = Mapping[str, Columns]
_STYLE = {"pd": ("tab:blue", "PD"), "rise_nn": ("tab:red", "RISE-NN")}


def _by_type(series: Series, field: str) -> Columns | None:
    """The first topic whose columns include ``field`` (topic names do not matter)."""
    return next((cols for cols in series.values() if field in cols), None)


def plot_scenario(
    series_by_controller: Mapping[str, Series], out_png: str | os.PathLike[str], title: str
) -> None:
    """Write a PNG: y (and q) with qd in um vs t in ms; u; NN weights when any run has them."""
    states = {name: _by_type(s, "e1") for name, s in series_by_controller.items()}
    has_weights = any(c is not None and c["weights"].size for c in states.values())
    rows = 3 if has_weights else 2
    fig, axes = plt.subplots(rows, 1, figsize=(8, 2.6 * rows), sharex=True)
    reference_drawn = False
    for name, series in series_by_controller.items():
        cs = states[name]
        if cs is None:
            continue
        color, label = _STYLE.get(name, (None, name))
        t_ms = cs["t"] * 1e3
        if not reference_drawn:
            axes[0].plot(t_ms, cs["qd"] * 1e6, "k--", lw=1, label="reference $q_d$")
            reference_drawn = True
        axes[0].plot(t_ms, cs["y"] * 1e6, color=color, lw=1.2, label=f"{label} y")
        plant = _by_type(series, "q_dot")
        if plant is not None and plant["t"].shape == cs["t"].shape:
            axes[0].plot(t_ms, plant["q"] * 1e6, color=color, lw=0.8, ls=":", label=f"{label} q")
        axes[1].plot(t_ms, cs["u"], color=color, lw=1, label=label)
        if has_weights and cs["weights"].size:
            w = np.asarray(cs["weights"], dtype=float)
            axes[2].plot(t_ms, w, color=color, lw=0.7, alpha=0.8)
            axes[2].plot([], [], color=color, label=f"{label} weights")
    axes[0].set_ylabel("displacement [um]")
    axes[1].set_ylabel("control input u [V]")
    if has_weights:
        axes[2].set_ylabel("NN weights W")
    axes[-1].set_xlabel("time [ms]")
    for ax in axes:
        ax.grid(True, alpha=0.3)
        if ax.get_legend_handles_labels()[0]:
            ax.legend(loc="best", fontsize=8)
    axes[0].set_title(title)
    fig.tight_layout()
    fig.savefig(out_png, dpi=120)
    plt.close(fig)
