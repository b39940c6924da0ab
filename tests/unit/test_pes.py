"""PES scoring as the HDD benchmark does it (hdd_tools.analysis.pes): synthetic signals with known answers."""
from __future__ import annotations

import math

import numpy as np
import pytest

from hdd_tools.analysis.pes import pes_psd, score_pes, summarise, transient_samples

SECTORS = 220
TS = 60.0 / 7200.0 / SECTORS


def test_the_benchmark_transient_is_264_samples() -> None:
    assert transient_samples(TS) == 264  # 10 ms at 26.4 kHz (evperf.m: time >= 10e-3)
    assert transient_samples(TS, 0.0) == 0
    assert transient_samples(1e-3, 2.5e-3) == 3


def test_hand_worked_two_revolutions_of_three_sectors() -> None:
    # revolutions [1 2 3] and [3 2 1]: RPE = [2 2 2]; NRPE = [-1 0 1 | 1 0 -1];
    # per-sector variances (N-1) = 2, 0, 2 -> mean 4/3; PES mean 2, sum of squares 4 over 5 -> 0.8.
    s = score_pes([1.0, 2.0, 3.0, 3.0, 2.0, 1.0], 3, scale=1.0)
    assert s.revolutions == 2
    assert s.rpe == pytest.approx([2.0, 2.0, 2.0]) and s.rpe_pp == 0.0
    assert s.nrpe_3sigma == pytest.approx(3.0 * math.sqrt(4.0 / 3.0), rel=1e-15)
    assert s.total_3sigma == pytest.approx(3.0 * math.sqrt(0.8), rel=1e-15)
    assert s.tpe_pp == 2.0


def test_skip_and_a_partial_last_revolution() -> None:
    # skip 1 -> [0 4 | 2 6 | 1]: RPE = [1 5] (p-p 4); NRPE rows [-1 -1], [1 1], per-sector var 2 -> 3 sqrt(2).
    # The trailing partial revolution counts only in the total 3 sigma and TPE p-p (as PES_PlotTD/PESEval do).
    s = score_pes([100.0, 0.0, 4.0, 2.0, 6.0, 1.0], 2, skip=1, scale=1.0)
    assert s.revolutions == 2 and s.rpe == pytest.approx([1.0, 5.0]) and s.rpe_pp == pytest.approx(4.0)
    assert s.nrpe_3sigma == pytest.approx(3.0 * math.sqrt(2.0))
    assert s.total_3sigma == pytest.approx(3.0 * np.std([0.0, 4.0, 2.0, 6.0, 1.0], ddof=1))
    assert s.tpe_pp == 6.0


def test_a_multisine_at_spindle_harmonics_is_rpe_only() -> None:
    k = np.arange(SECTORS * 50)
    t = k * TS
    # 120 Hz and 360 Hz (1st and 3rd harmonic): periodic per revolution, sampled 220 times a revolution.
    pes = 0.10 * np.cos(2 * math.pi * 120.0 * t) + 0.02 * np.sin(2 * math.pi * 360.0 * t + 0.3)
    s = score_pes(pes, SECTORS, skip=transient_samples(TS))
    assert s.nrpe_3sigma < 1e-10
    revolution = pes[:SECTORS] * 100.0
    assert s.rpe_pp == pytest.approx(revolution.max() - revolution.min(), rel=1e-12)
    # A single cosine whose samples hit both peaks: p-p = 2 A exactly, in % of track.
    single = score_pes(0.10 * np.cos(2 * math.pi * 120.0 * t), SECTORS)
    assert single.rpe_pp == pytest.approx(20.0, rel=1e-12) and single.nrpe_3sigma < 1e-10
    assert single.total_3sigma == pytest.approx(3 * 10.0 / math.sqrt(2) * math.sqrt(len(t) / (len(t) - 1)),
                                                rel=1e-9)


def test_white_noise_is_nrpe_only() -> None:
    sigma, revolutions = 0.01, 1000
    pes = np.random.Generator(np.random.PCG64(17)).standard_normal(SECTORS * revolutions) * sigma
    s = score_pes(pes, SECTORS)
    assert s.nrpe_3sigma == pytest.approx(3.0, rel=0.01)  # 3 sigma = 3 % of track
    assert s.total_3sigma == pytest.approx(3.0, rel=0.01)
    # The RPE left is the mean of 1000 revolutions: std sigma/sqrt(1000); its p-p over 220 sectors ~ 5.5 times that.
    assert s.rpe_pp < 7.0 * 1.0 / math.sqrt(revolutions)
    assert s.rpe_pp < 0.1 * s.nrpe_3sigma


def test_a_sine_off_the_spindle_harmonics_is_mostly_nrpe() -> None:
    t = np.arange(SECTORS * 400) * TS
    s = score_pes(0.05 * np.sin(2 * math.pi * 1000.3 * t), SECTORS)
    assert s.nrpe_3sigma == pytest.approx(3 * 5.0 / math.sqrt(2), rel=0.01)
    assert s.rpe_pp < 0.05 * s.nrpe_3sigma


def test_summary_is_the_mean_and_the_worst() -> None:
    a = score_pes([1.0, 2.0, 3.0, 3.0, 2.0, 1.0], 3, scale=1.0)
    b = score_pes([0.0, 4.0, 2.0, 6.0], 2, scale=1.0)
    s = summarise([a, b])
    assert s.count == 2
    assert s.nrpe_3sigma_mean == pytest.approx((a.nrpe_3sigma + b.nrpe_3sigma) / 2)
    assert s.nrpe_3sigma_worst == max(a.nrpe_3sigma, b.nrpe_3sigma)
    assert s.rpe_pp_worst == 4.0 and s.rpe_pp_mean == 2.0


def test_bad_inputs_are_refused_with_a_reason() -> None:
    with pytest.raises(ValueError, match="at least 2 complete revolutions"):
        score_pes(np.zeros(300), SECTORS)
    with pytest.raises(ValueError, match="at least 2 complete revolutions"):
        score_pes(np.zeros(500), SECTORS, skip=264)
    with pytest.raises(ValueError, match="NaN"):
        score_pes(np.r_[np.zeros(500), np.nan], SECTORS)
    with pytest.raises(ValueError, match="1-D"):
        score_pes(np.zeros((2, 440)), SECTORS)
    with pytest.raises(ValueError, match="sectors per revolution"):
        score_pes(np.zeros(440), 0)
    with pytest.raises(ValueError, match="skip"):
        score_pes(np.zeros(440), SECTORS, skip=-1)
    with pytest.raises(ValueError, match="sample time"):
        transient_samples(0.0)
    with pytest.raises(ValueError, match="no scores"):
        summarise([])


def test_psd_of_white_noise_is_flat_at_twice_the_variance_times_ts() -> None:
    sigma = 0.02
    x = np.random.Generator(np.random.PCG64(5)).standard_normal(16384 * 20) * sigma
    f, psd = pes_psd(x, TS)
    assert f[1] == pytest.approx(1 / (TS * 16384)) and f[-1] == pytest.approx(0.5 / TS)
    assert np.mean(psd[1:-1]) == pytest.approx(2 * sigma ** 2 * TS, rel=0.01)
    assert np.sum(psd[1:-1]) * f[1] == pytest.approx(sigma ** 2, rel=0.01)


def test_psd_matches_scipy_welch_with_the_same_window() -> None:
    import scipy.signal as sig

    t = np.arange(8192 * 6) * TS
    x = 0.1 * np.sin(2 * math.pi * 1234.5 * t) + np.random.Generator(np.random.PCG64(6)).standard_normal(t.size) * 1e-3
    f, psd = pes_psd(x, TS, 8192)
    window = sig.windows.hann(8192 + 2)[1:-1]  # MATLAB hanning(N)
    f_ref, psd_ref = sig.welch(x, fs=1 / TS, window=window, noverlap=4096, detrend=False, scaling="density")
    assert np.array_equal(f, f_ref) or f == pytest.approx(f_ref, rel=1e-12)
    # PES_FFT.m normalises by 3N/8 instead of the exact window energy and does not halve DC/Nyquist: O(1/N) apart.
    assert psd[1:-1] == pytest.approx(psd_ref[1:-1], rel=1e-3)
    with pytest.raises(ValueError, match="even"):
        pes_psd(x, TS, 1001)
    with pytest.raises(ValueError, match="at least nfft"):
        pes_psd(x[:100], TS, 8192)
