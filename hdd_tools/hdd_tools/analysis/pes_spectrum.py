"""The PES spectrum as the field reads it: the power spectrum of the NRPE and of the RPE apart, and the
cumulative 3 sigma (the 3 sigma of everything below each frequency), from a PES sequence.

RPE: the per-sector mean over the revolutions (pes.score_pes), its spectrum on the spindle harmonics (exact:
one revolution's DFT). NRPE: the PES minus the RPE, Welch-averaged (one revolution per segment... here segments
of ``nfft`` samples, Hann window), one-sided, scaled so that its sum over the bins times the bin width is the
variance. Cumulative 3 sigma: 3 sqrt(cumulative sum of the variance per bin).
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.signal

from hdd_tools.analysis.pes import score_pes


@dataclass(frozen=True)
class PesSpectrum:
    nrpe_frequency: np.ndarray  # [Hz]
    nrpe_psd: np.ndarray  # [unit^2/Hz], one-sided
    nrpe_cumulative_3sigma: np.ndarray  # [unit]
    rpe_frequency: np.ndarray  # the spindle harmonics [Hz]
    rpe_power: np.ndarray  # variance per harmonic [unit^2]
    rpe_cumulative_3sigma: np.ndarray
    nrpe_3sigma: float  # pes.score_pes's (per-sector variances), for comparison with the cumulative's end
    rpe_3sigma: float  # 3 std of the RPE over a revolution


def pes_spectrum(pes: np.ndarray, sample_time: float, sectors: int, skip: int = 0, nfft: int = 4096
                 ) -> PesSpectrum:
    """``pes`` in any unit (tracks x 100 for % of track); the scored window as score_pes takes it."""
    s = score_pes(pes, sectors, skip, scale=1.0)
    window = np.asarray(pes, float)[skip:skip + s.revolutions * sectors]
    rpe = np.asarray(s.rpe)
    nrpe = window - np.tile(rpe, s.revolutions)
    f, psd = scipy.signal.welch(nrpe, fs=1.0 / sample_time, window="hann", nperseg=min(nfft, len(nrpe)),
                                detrend=False, scaling="density")
    df = f[1] - f[0]
    cumulative = 3.0 * np.sqrt(np.cumsum(psd) * df)
    R = np.fft.rfft(rpe - rpe.mean()) / sectors
    power = np.abs(R) ** 2 * 2.0
    if sectors % 2 == 0:
        power[-1] /= 2.0  # the Nyquist bin is not doubled
    rpe_f = np.arange(len(R)) / (sectors * sample_time)
    return PesSpectrum(f, psd, cumulative, rpe_f, power, 3.0 * np.sqrt(np.cumsum(power)), s.nrpe_3sigma,
                       3.0 * float(np.std(rpe)))
