"""The PES spectrum of a recorded HDD-benchmark run, as the field reads it: the NRPE's power spectral density and
its cumulative 3 sigma, the RPE's power per spindle harmonic and its cumulative 3 sigma (analysis.pes_spectrum),
from the PES = (y - qd) / track pitch of the bag's ControllerState (the scorer's PES, analysis.scorer.pes_of_run),
and the figure that puts several controllers side by side."""
from __future__ import annotations

import os
from collections.abc import Mapping, Sequence
from dataclasses import dataclass

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np

from hdd_common.topics import CONTROLLER_STATE, MEASUREMENT
from hdd_plant_pkg.benchmark.parameter_sets import SECTORS_PER_REVOLUTION, TRACK_PITCH
from hdd_tools.analysis.pes import PERCENT_PER_TRACK, position_error_tracks, score_pes, transient_samples
from hdd_tools.analysis.pes_spectrum import PesSpectrum, pes_spectrum
from hdd_tools.bag.reader import Bag, open_bag
from hdd_tools.bag.series import read_series


@dataclass(frozen=True)
class BagPesSpectrum:
    spectrum: PesSpectrum  # in % of the track pitch
    nrpe_3sigma: float  # score_pes's, of the same window [%TP]
    rpe_pp: float
    revolutions: int


def bag_pes_spectrum(bag: Bag | str | os.PathLike[str], nfft: int = 4096) -> BagPesSpectrum:
    """The spectrum of one recorded track-following run on the benchmark plant, its first 10 ms skipped."""
    opened = bag if isinstance(bag, Bag) else open_bag(bag)
    series = read_series(opened, [CONTROLLER_STATE, MEASUREMENT], fields={
        CONTROLLER_STATE: ("t", "sample", "y", "qd"), MEASUREMENT: ("t", "sample_time")})
    state = series[CONTROLLER_STATE]
    if not np.array_equal(state["sample"], np.arange(len(state["sample"]))):
        raise ValueError(f"{CONTROLLER_STATE}: samples are not 0 .. n-1 in order")
    sample_time = float(series[MEASUREMENT]["sample_time"][0])  # the plant's Te, as it sends it
    pes = PERCENT_PER_TRACK * position_error_tracks(state["y"], state["qd"], TRACK_PITCH)
    skip = transient_samples(sample_time)
    score = score_pes(pes, SECTORS_PER_REVOLUTION, skip, scale=1.0)
    return BagPesSpectrum(pes_spectrum(pes, sample_time, SECTORS_PER_REVOLUTION, skip, nfft), score.nrpe_3sigma,
                          score.rpe_pp, score.revolutions)


def spectra_figure(path: str, title: str, spectra: Mapping[str, BagPesSpectrum],
                   band_edges_hz: Sequence[float] = ()) -> None:
    """Log-frequency panels: the NRPE's PSD over its cumulative 3 sigma (band edges marked), the RPE's power per
    spindle harmonic over its cumulative 3 sigma; the legends give each curve's end beside score_pes's."""
    fig, axes = plt.subplots(2, 2, figsize=(13, 8.5), sharex="col")
    (psd_ax, rpe_ax), (cum_ax, rpe_cum_ax) = axes
    for i, (name, s) in enumerate(spectra.items()):
        sp, colour = s.spectrum, f"C{i % 10}"
        psd_ax.loglog(sp.nrpe_frequency[1:], sp.nrpe_psd[1:], lw=0.7, color=colour, label=name)
        cum_ax.semilogx(sp.nrpe_frequency[1:], sp.nrpe_cumulative_3sigma[1:], lw=1.2, color=colour,
                        label=f"{name}: {sp.nrpe_cumulative_3sigma[-1]:.2f} (score_pes {s.nrpe_3sigma:.2f})")
        rpe_ax.loglog(sp.rpe_frequency[1:], sp.rpe_power[1:], "o", ms=2.5, mfc="none", color=colour, label=name)
        rpe_cum_ax.semilogx(sp.rpe_frequency[1:], sp.rpe_cumulative_3sigma[1:], drawstyle="steps-post", lw=1.2,
                            color=colour, label=f"{name}: {sp.rpe_cumulative_3sigma[-1]:.2f} "
                                               f"(RPE p-p {s.rpe_pp:.2f})")
    for edge in band_edges_hz:
        if 0.0 < edge < float("inf"):
            for ax in (psd_ax, cum_ax):
                ax.axvline(edge, color="grey", ls=":", lw=0.7)
    for ax, heading, unit in ((psd_ax, "NRPE power spectral density", "[(%TP)² / Hz]"),
                              (cum_ax, "NRPE cumulative 3σ (of everything below each frequency)", "[%TP]"),
                              (rpe_ax, "RPE power per spindle harmonic", "[(%TP)²]"),
                              (rpe_cum_ax, "RPE cumulative 3σ", "[%TP]")):
        ax.set_title(heading, fontsize=9)
        ax.set_ylabel(unit)
        ax.grid(True, which="both", alpha=0.3)
        ax.legend(fontsize=7)
    for ax in axes[1]:
        ax.set_xlabel("frequency [Hz]")
    fig.suptitle(title, fontsize=10)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
