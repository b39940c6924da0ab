"""Position-error-signal scoring as the HDD benchmark does it (example1/evperf.m, PES_PlotTD.m, PESEval.m).

From a PES sequence (any plant, any unit): skip the transient, reshape the complete revolutions into
revolutions x sectors; RPE (repeatable position error) is the per-sector mean over revolutions, NRPE the rest.
    NRPE 3 sigma = 3 sqrt(mean over sectors of the per-sector variance (N-1))     (PES_PlotTD.m line 43, evperf 75)
    RPE p-p      = max(RPE) - min(RPE)                                              (PES_PlotTD.m line 41)
    total 3 sigma = 3 std(PES) (N-1), TPE p-p = max(PES) - min(PES)                 (PESEval.m line 59; PES_PlotTD 42)
Scores are in % of the track pitch when the PES is given in tracks (evperf.m line 69: PES * 1e2).
"""
from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

FloatArray = NDArray[np.float64]

TRANSIENT_SECONDS = 10e-3
"""evperf.m line 68: only samples at t >= 10 ms are scored."""
PERCENT_PER_TRACK = 1e2


def transient_samples(sample_time: float, transient: float = TRANSIENT_SECONDS) -> int:
    """Number of samples with k Ts < transient (264 at the benchmark's 26.4 kHz and 10 ms)."""
    if not (math.isfinite(sample_time) and sample_time > 0.0):
        raise ValueError(f"sample time must be finite and > 0, got {sample_time!r}")
    if not (math.isfinite(transient) and transient >= 0.0):
        raise ValueError(f"transient must be finite and >= 0, got {transient!r}")
    return max(0, math.ceil(transient / sample_time - 1e-9))


@dataclass(frozen=True)
class PesScore:
    """Scores of one run (in the unit of the PES times ``scale``; % of track pitch by default)."""

    nrpe_3sigma: float
    rpe_pp: float
    total_3sigma: float
    tpe_pp: float
    revolutions: int
    rpe: FloatArray  # per sector of the scored window (sector 0 = first scored sample)
    nrpe_sigma_per_sector: FloatArray


def score_pes(pes: ArrayLike, sectors_per_revolution: int, skip: int = 0, scale: float = PERCENT_PER_TRACK
              ) -> PesScore:
    """Score a PES sequence: drop the first ``skip`` samples, multiply by ``scale``, use the complete
    revolutions for RPE and NRPE (PES_PlotTD.m lines 24-43) and every scored sample for the total 3 sigma and TPE."""
    x = np.asarray(pes, dtype=np.float64)
    if x.ndim != 1:
        raise ValueError(f"PES must be a 1-D sequence, got shape {x.shape}")
    if isinstance(sectors_per_revolution, bool) or not isinstance(sectors_per_revolution, int) \
            or sectors_per_revolution < 1:
        raise ValueError(f"sectors per revolution must be an integer >= 1, got {sectors_per_revolution!r}")
    if isinstance(skip, bool) or not isinstance(skip, int) or skip < 0:
        raise ValueError(f"skip must be an integer >= 0, got {skip!r}")
    scored = x[skip:] * scale
    revolutions = scored.size // sectors_per_revolution
    if revolutions < 2:
        raise ValueError(f"need at least 2 complete revolutions of {sectors_per_revolution} samples after "
                         f"skipping {skip}, got {scored.size} samples")
    if not np.all(np.isfinite(scored)):
        raise ValueError("PES contains NaN or infinite values (an unstable loop?)")
    table = scored[:revolutions * sectors_per_revolution].reshape(revolutions, sectors_per_revolution)
    rpe = table.mean(axis=0)
    nrpe_sigma = (table - rpe).std(axis=0, ddof=1)
    return PesScore(
        nrpe_3sigma=3.0 * math.sqrt(float(np.mean(nrpe_sigma ** 2))),
        rpe_pp=float(rpe.max() - rpe.min()),
        total_3sigma=3.0 * float(scored.std(ddof=1)),
        tpe_pp=float(scored.max() - scored.min()),
        revolutions=revolutions,
        rpe=rpe,
        nrpe_sigma_per_sector=nrpe_sigma,
    )


ONLINE_RTOL = 1e-12
"""Largest relative difference of score_pes_sums' NRPE 3 sigma and total 3 sigma from score_pes' (RPE p-p, TPE
p-p and the RPE are equal bit for bit). score_pes takes each variance in two passes (deviations from the mean, then
their squares); the online sums cannot know the mean before the end, so they sum x - c and (x - c)^2 with c one
of the sector's own samples. Both round each of R (revolutions) additions once: the sums' relative error is at
most R eps (998 revolutions: 2.2e-13), and the one-pass difference scales it by 1 + (mean - c)^2 / variance, a few
for a shift c within 2 sigma of the mean. Measured on the 66M-sample benchmark sweep (300 runs of 998 revolutions):
at most 5.6e-16, a few units in the last place."""


def score_pes_sums(sector_sum: ArrayLike, shift: ArrayLike, shifted_sum: ArrayLike, shifted_square: ArrayLike,
                   tail: ArrayLike, minimum: float, maximum: float, finite: bool, revolutions: int,
                   skip: int = 0) -> PesScore:
    """score_pes from one run's online sums (engine.pes_sums: per sector, the sum of x over the complete
    revolutions, revolution 0's x as shift c, the sums of x - c and (x - c)^2; the samples after the last complete
    revolution; min, max and whether every scored x is finite), x already scaled. The RPE and its p-p and the TPE
    p-p equal score_pes' bit for bit; NRPE 3 sigma and total 3 sigma to ONLINE_RTOL. The same refusals as
    score_pes (fewer than 2 revolutions, a non-finite PES)."""
    sums = np.asarray(sector_sum, dtype=np.float64)
    sectors = sums.size
    rest = np.asarray(tail, dtype=np.float64)
    if revolutions < 2:
        raise ValueError(f"need at least 2 complete revolutions of {sectors} samples after skipping {skip}, got "
                         f"{revolutions * sectors + rest.size} samples")
    if not finite:
        raise ValueError("PES contains NaN or infinite values (an unstable loop?)")
    rpe = sums / revolutions
    d_sum = np.asarray(shifted_sum, dtype=np.float64)
    spread = np.maximum(np.asarray(shifted_square, dtype=np.float64) - d_sum * d_sum / revolutions, 0.0)
    nrpe_sigma = np.sqrt(spread / (revolutions - 1))
    count = revolutions * sectors + rest.size
    # Chan et al.'s combination of groups: the sectors' spreads about their means, the means' spread about the
    # mean of all, the samples after the table. Every mean is taken relative to the first sample c0 from the
    # shifted sums (sector mean - c0 = (c - c0) + shifted_sum / R), not from the RPE: a PES whose mean is large
    # against its spread would otherwise lose the RPE's rounding, squared.
    c = np.asarray(shift, dtype=np.float64)
    c0 = float(c[0])
    offsets = (c - c0) + d_sum / revolutions
    rest_offsets = rest - c0
    mean_offset = (revolutions * float(np.sum(offsets)) + float(np.sum(rest_offsets))) / count
    total_spread = float(np.sum(spread)) + revolutions * float(np.sum((offsets - mean_offset) ** 2)) \
        + float(np.sum((rest_offsets - mean_offset) ** 2))
    return PesScore(
        nrpe_3sigma=3.0 * math.sqrt(float(np.mean(nrpe_sigma ** 2))),
        rpe_pp=float(rpe.max() - rpe.min()),
        total_3sigma=3.0 * math.sqrt(total_spread / (count - 1)),
        tpe_pp=float(maximum - minimum),
        revolutions=revolutions,
        rpe=rpe,
        nrpe_sigma_per_sector=nrpe_sigma,
    )


@dataclass(frozen=True)
class PesSummary:
    """Mean and worst (largest) of each score over plant variations, as the benchmark's problem statement asks
    (example1/00Readme.txt: "all variation models, evaluate the mean and the worst value")."""

    count: int
    nrpe_3sigma_mean: float
    nrpe_3sigma_worst: float
    rpe_pp_mean: float
    rpe_pp_worst: float
    total_3sigma_mean: float
    total_3sigma_worst: float


def summarise(scores: Sequence[PesScore]) -> PesSummary:
    """Mean and worst over the given runs (one per variation)."""
    if len(scores) == 0:
        raise ValueError("no scores to summarise")
    nrpe = np.array([s.nrpe_3sigma for s in scores])
    rpe = np.array([s.rpe_pp for s in scores])
    total = np.array([s.total_3sigma for s in scores])
    return PesSummary(len(scores), float(nrpe.mean()), float(nrpe.max()), float(rpe.mean()), float(rpe.max()),
                      float(total.mean()), float(total.max()))


PSD_FFT_LENGTH = 16384
"""PESEval.m line 22: NFFT of the PES spectrum."""


def pes_psd(pes: ArrayLike, sample_time: float, nfft: int = PSD_FFT_LENGTH) -> tuple[FloatArray, FloatArray]:
    """One-sided power spectral density of a PES as PES_FFT.m computes it (lines 31-45, option 'psd'): MATLAB's
    hanning(nfft) (no zero end points), 50 % overlap, segments averaged, |FFT/(nfft/2)|^2/2 / dF / (3/8).
    Returns (frequencies 0..Fs/2 [Hz], PSD [unit^2/Hz]); sum(PSD) dF is about the variance."""
    x = np.asarray(pes, dtype=np.float64)
    if x.ndim != 1:
        raise ValueError(f"PES must be a 1-D sequence, got shape {x.shape}")
    if isinstance(nfft, bool) or not isinstance(nfft, int) or nfft < 2 or nfft % 2:
        raise ValueError(f"nfft must be an even integer >= 2, got {nfft!r}")
    if not (math.isfinite(sample_time) and sample_time > 0.0):
        raise ValueError(f"sample time must be finite and > 0, got {sample_time!r}")
    segments = (x.size // nfft) * 2 - 1
    if segments < 1:
        raise ValueError(f"need at least nfft = {nfft} samples, got {x.size}")
    half = nfft // 2
    window = 0.5 * (1.0 - np.cos(2.0 * math.pi * np.arange(1, nfft + 1) / (nfft + 1)))
    power = np.zeros(half + 1)
    for i in range(segments):
        spectrum = np.fft.fft(window * x[half * i:half * i + nfft])[:half + 1]
        power += np.abs(spectrum / half) ** 2 / 2.0
    df = 1.0 / (sample_time * nfft)
    return df * np.arange(half + 1), power / segments / df / (3.0 / 8.0)


def position_error_tracks(y: ArrayLike, reference: ArrayLike, track_pitch: float) -> FloatArray:
    """The PES in tracks from a measured position y and its reference (both in metres): (y - reference) / pitch
    (the benchmark's PES is the head's position error; example1's reference is 0)."""
    return (np.asarray(y, dtype=np.float64) - np.asarray(reference, dtype=np.float64)) / track_pitch
