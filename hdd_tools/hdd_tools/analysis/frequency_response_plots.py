"""Figures of measured frequency responses as the field draws them: Bode of P, C and L (measured dots, only
where the coherence is above the threshold, over the analytic lines) with the coherence under them, and the
error rejection |S| with |T|, the peak of |S|, its -3 dB and 0 dB crossings, and the coherence; for the
multirate loops, the error rejection of several loops on one figure and the plant at the two rates (the
fast-rate G at f and at its image, the lifted plant's P_0, P_1 and the held-input P that is measured)."""
from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np

from hdd_tools.analysis.frequency_response import Response
from hdd_tools.analysis.frequency_response_models import COHERENCE_THRESHOLD, SensitivityFigures


@dataclass(frozen=True)
class Curve:
    """One response to draw: its measured estimate (on the excited bins) and the analytic line (fine grid)."""

    label: str
    measured: Response
    excited: np.ndarray  # bool mask of measured.frequency
    analytic_frequency: np.ndarray
    analytic: np.ndarray


def _db(x: np.ndarray) -> np.ndarray:
    return 20.0 * np.log10(np.abs(x))


def _deg(x: np.ndarray) -> np.ndarray:
    return np.degrees(np.angle(x))


def _draw(ax_mag, ax_phase, ax_coh, curve: Curve, colour: str) -> None:
    m = curve.measured
    good = curve.excited & (m.coherence > COHERENCE_THRESHOLD)
    ax_mag.semilogx(curve.analytic_frequency, _db(curve.analytic), "-", color=colour, lw=1.0,
                    label=f"{curve.label} analytic")
    ax_mag.semilogx(m.frequency[good], _db(m.value[good]), "o", color=colour, ms=2.5, mfc="none", mew=0.7,
                    label=f"{curve.label} measured (coh > {COHERENCE_THRESHOLD:g})")
    ax_phase.semilogx(curve.analytic_frequency, _deg(curve.analytic), "-", color=colour, lw=1.0)
    ax_phase.semilogx(m.frequency[good], _deg(m.value[good]), "o", color=colour, ms=2.5, mfc="none", mew=0.7)
    ax_coh.semilogx(m.frequency[curve.excited], m.coherence[curve.excited], "-", color=colour, lw=0.8,
                    label=curve.label)


def _phase_axis(ax) -> None:
    ax.set_ylabel("phase [deg]")
    ax.set_ylim(-185, 185)
    ax.set_yticks(range(-180, 181, 90))


def _coherence_axis(ax) -> None:
    ax.axhline(COHERENCE_THRESHOLD, color="k", ls=":", lw=0.8)
    ax.set_ylim(0, 1.05)
    ax.set_ylabel("coherence")


def _save(fig, axes, path: str, title: str) -> None:
    for ax in np.ravel(axes):
        ax.grid(True, which="both", alpha=0.3)
    fig.suptitle(title, fontsize=10)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


COLOURS = ("C0", "C3", "C2", "C1")


def bode_figure(path: str, title: str, panels: Sequence[tuple[str, Sequence[Curve]]]) -> None:
    """One column per panel (e.g. P, C, L): magnitude, phase, coherence."""
    fig, axes = plt.subplots(3, len(panels), figsize=(5.2 * len(panels), 9.5), sharex=True,
                             gridspec_kw={"height_ratios": (3, 2, 1.2)}, squeeze=False)
    for col, (name, curves) in enumerate(panels):
        for i, curve in enumerate(curves):
            _draw(axes[0, col], axes[1, col], axes[2, col], curve, COLOURS[i % len(COLOURS)])
        axes[0, col].set_title(name)
        axes[0, col].set_ylabel("magnitude [dB]")
        axes[0, col].legend(fontsize=7)
        _phase_axis(axes[1, col])
        _coherence_axis(axes[2, col])
        axes[2, col].set_xlabel("frequency [Hz]")
    _save(fig, axes, path, title)


def _mark(ax, value: float, colour: str, style: str, label: str) -> None:
    if math.isfinite(value):
        ax.axvline(value, color=colour, ls=style, lw=0.9, label=label)


def sensitivity_figure(path: str, title: str, S: Curve, T: Curve, analytic: SensitivityFigures,
                       measured: SensitivityFigures) -> None:
    """The error-rejection curve |S| and |T| (dB), their phases, the coherence; the analytic and measured peak of
    |S| and its -3 dB / 0 dB crossings marked."""
    fig, axes = plt.subplots(3, 1, figsize=(10, 10), sharex=True, gridspec_kw={"height_ratios": (3, 2, 1.2)})
    _draw(axes[0], axes[1], axes[2], S, "C0")
    _draw(axes[0], axes[1], axes[2], T, "C2")
    axes[0].plot([analytic.peak_hz], [analytic.peak_db], "kv", ms=7,
                 label=f"analytic peak {analytic.peak_db:.2f} dB at {analytic.peak_hz:.0f} Hz")
    axes[0].plot([measured.peak_hz], [measured.peak_db], "rv", ms=6, mfc="none",
                 label=f"measured peak {measured.peak_db:.2f} dB at {measured.peak_hz:.0f} Hz")
    _mark(axes[0], analytic.minus_3db_hz, "k", "--", f"|S| = -3 dB: {analytic.minus_3db_hz:.0f} Hz analytic, "
          f"{measured.minus_3db_hz:.0f} Hz measured")
    _mark(axes[0], analytic.zero_db_hz, "k", ":", f"|S| = 0 dB: {analytic.zero_db_hz:.0f} Hz analytic, "
          f"{measured.zero_db_hz:.0f} Hz measured")
    axes[0].axhline(0.0, color="grey", lw=0.6)
    axes[0].set_ylabel("magnitude [dB]")
    axes[0].set_title("error rejection |S| (output disturbance to error) and |T| = |1 - S|")
    axes[0].legend(fontsize=7, loc="lower right")
    _phase_axis(axes[1])
    _coherence_axis(axes[2])
    axes[2].legend(fontsize=7)
    axes[2].set_xlabel("frequency [Hz]")
    _save(fig, axes, path, title)


def overlay_figure(path: str, title: str, curves: Sequence[Curve]) -> None:
    """Several loops' responses (e.g. every design's |S|) on one Bode: magnitude, phase, coherence."""
    fig, axes = plt.subplots(3, 1, figsize=(10, 10), sharex=True, gridspec_kw={"height_ratios": (3, 2, 1.2)})
    for i, curve in enumerate(curves):
        _draw(axes[0], axes[1], axes[2], curve, f"C{i % 10}")
    axes[0].axhline(0.0, color="grey", lw=0.6)
    axes[0].set_ylabel("magnitude [dB]")
    axes[0].legend(fontsize=7, ncol=2, loc="lower right")
    _phase_axis(axes[1])
    _coherence_axis(axes[2])
    axes[2].legend(fontsize=7, ncol=3)
    axes[2].set_xlabel("frequency [Hz]")
    _save(fig, axes, path, title)


def lifting_figure(path: str, title: str, frequency: np.ndarray, fast_images: np.ndarray, polyphase: np.ndarray,
                   measured: Curve) -> None:
    """The plant of a 2x multirate loop at the two rates on the PES-rate band: the fast-rate G at f and at its
    image 1/Ts - f (``fast_images``, (2, f)), the lifted plant's inputs P_0, P_1 (``polyphase``, (2, f)), and the
    held-input P = P_0 + P_1 analytic with its measured estimate."""
    fig, axes = plt.subplots(2, 1, figsize=(10, 8.5), sharex=True, gridspec_kw={"height_ratios": (3, 2)})
    lines = (("G(f): the plant at the input rate Ts/2", fast_images[0], "C7", "--"),
             ("G at the image 1/Ts - f (folded onto f by the PES sampling)", fast_images[1], "C1", ":"),
             ("P_0: first half-sample command to the PES", polyphase[0], "C0", "-"),
             ("P_1: second half-sample command to the PES", polyphase[1], "C3", "-"))
    for label, value, colour, style in lines:
        axes[0].semilogx(frequency, _db(value), style, color=colour, lw=1.0, label=label)
        axes[1].semilogx(frequency, _deg(value), style, color=colour, lw=0.8)
    held = np.sum(polyphase, axis=0)
    axes[0].semilogx(frequency, _db(held), "-", color="k", lw=1.3, label="P = P_0 + P_1: held command (analytic)")
    axes[1].semilogx(frequency, _deg(held), "-", color="k", lw=1.3)
    m = measured.measured
    good = measured.excited & (m.coherence > COHERENCE_THRESHOLD)
    axes[0].semilogx(m.frequency[good], _db(m.value[good]), "o", color="C2", ms=2.5, mfc="none", mew=0.7,
                     label=f"{measured.label} (coh > {COHERENCE_THRESHOLD:g})")
    axes[1].semilogx(m.frequency[good], _deg(m.value[good]), "o", color="C2", ms=2.5, mfc="none", mew=0.7)
    axes[0].set_ylabel("magnitude [dB]")
    axes[0].legend(fontsize=7, loc="lower left")
    _phase_axis(axes[1])
    axes[1].set_xlabel("frequency [Hz] (PES rate: up to its Nyquist frequency 1 / (2 Ts))")
    _save(fig, axes, path, title)
