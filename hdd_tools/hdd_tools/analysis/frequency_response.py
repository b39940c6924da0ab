"""Frequency responses estimated from signals recorded in a running loop (no middleware): the H1 estimator with
its coherence, as a servo analyser computes them.

In a closed loop the plant cannot be estimated from (u, y) alone (the noise is fed back); with an excitation r
added at the plant input (u = C e + r), every response is a ratio of cross spectra with r:
    P = S_ry / S_ru,   S = S_ru / S_rr,   T = S_r(r-u) / S_rr,   L = T / S,   C = L / P;
with the excitation at the error (e = -y + r), S = S_re / S_rr, T = S_ry / S_rr, L = T / S, C = S_ru / S_re.
Each T is measured from its own signal (not as 1 - S), so its coherence says where it is known.
H1 = S_xy / S_xx and the coherence |S_xy|^2 / (S_xx S_yy) come from Welch averages (scipy.signal.csd).
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.signal


@dataclass(frozen=True)
class Response:
    frequency: np.ndarray  # [Hz]
    value: np.ndarray  # complex
    coherence: np.ndarray

    def db(self) -> np.ndarray:
        return 20.0 * np.log10(np.abs(self.value))

    def degrees(self) -> np.ndarray:
        return np.degrees(np.angle(self.value))


def h1(x: np.ndarray, y: np.ndarray, sample_time: float, nperseg: int, window: str = "boxcar") -> Response:
    """H1 estimate of y/x with the coherence of (x, y); ``window`` boxcar for a periodic excitation whose period
    divides nperseg (no leakage), hann otherwise."""
    fs = 1.0 / sample_time
    kw = {"fs": fs, "nperseg": nperseg, "window": window, "detrend": False}
    f, sxy = scipy.signal.csd(x, y, **kw)
    _, sxx = scipy.signal.welch(x, **kw)
    _, syy = scipy.signal.welch(y, **kw)
    with np.errstate(divide="ignore", invalid="ignore"):
        value = sxy / sxx
        coherence = np.abs(sxy) ** 2 / (sxx * syy)
    return Response(f, value, np.nan_to_num(coherence))


def ratio(num: Response, den: Response) -> Response:
    """num / den of two H1 estimates with the same excitation (e.g. P = (y/r) / (u/r)); coherence: the smaller."""
    return Response(num.frequency, num.value / den.value, np.minimum(num.coherence, den.coherence))


@dataclass(frozen=True)
class LoopResponses:
    P: Response
    C: Response
    L: Response
    S: Response
    T: Response


def from_input_excitation(r: np.ndarray, u: np.ndarray, y: np.ndarray, sample_time: float, nperseg: int,
                          window: str = "boxcar") -> LoopResponses:
    """r added to the command: u = C(-y) + r is the plant's input, y its output (the PES)."""
    ur, yr = h1(r, u, sample_time, nperseg, window), h1(r, y, sample_time, nperseg, window)
    P = ratio(yr, ur)
    # u/r is the input sensitivity 1 / (1 + C P) = S for a SISO loop; r - u is the controller's share, -C y, so
    # (r - u)/r = T with its own coherence (low where T is small: there 1 - S would hide a large relative error)
    S = ur
    T = h1(r, r - u, sample_time, nperseg, window)
    L = ratio(T, S)
    C = ratio(L, P)
    return LoopResponses(P, C, L, S, T)


def from_error_excitation(r: np.ndarray, e: np.ndarray, u: np.ndarray, y: np.ndarray, sample_time: float,
                          nperseg: int, window: str = "boxcar") -> LoopResponses:
    """r added to the error: the law sees e = -y + r (qd = 0) and commands u; y is the plant's output."""
    er, ur, yr = (h1(r, s, sample_time, nperseg, window) for s in (e, u, y))
    S = er
    C = ratio(ur, er)
    P = ratio(yr, ur)
    T = yr  # r - e = y
    L = ratio(T, S)
    return LoopResponses(P, C, L, S, T)


@dataclass(frozen=True)
class MultirateResponses:
    """A loop whose law sends several commands per sample (the HDD benchmark's half-sample inputs)."""

    P: Response  # the plant seen by a command held over the sample (r added to every command)
    C: tuple[Response, ...]  # e -> each command of the sample
    L: Response  # the loop broken at the error: T / S
    S: Response
    T: Response


def from_two_excitations(error_r: np.ndarray, error_e: np.ndarray, error_u: np.ndarray, error_y: np.ndarray,
                         input_r: np.ndarray, input_y: np.ndarray, sample_time: float, nperseg: int,
                         window: str = "boxcar") -> MultirateResponses:
    """Two runs with the same excitation: one at the error (e = -y + r; commands ``error_u`` (n, m)), one at the
    input (r added to every command). The first gives S = e/r, T = y/r, L = T/S and each C_j = (u_j/r)/S; the
    held-input plant needs the second: there y/r = P S, the same S (one linear loop), so P = (y/r)_input / S."""
    S = h1(error_r, error_e, sample_time, nperseg, window)
    T = h1(error_r, error_y, sample_time, nperseg, window)
    C = tuple(ratio(h1(error_r, error_u[:, j], sample_time, nperseg, window), S) for j in range(error_u.shape[1]))
    P = ratio(h1(input_r, input_y, sample_time, nperseg, window), S)
    return MultirateResponses(P, C, ratio(T, S), S, T)
