"""What a multirate loop's frequency responses are, from the plant's fast-rate transfer function (python-control).

A law that sends M commands per PES sample (u_0 .. u_{M-1}, each held for Ts/M) drives a plant sampled at Ts: the
loop is periodically time-varying at the input rate M/Ts, so it has no transfer function there, but seen at the
PES rate (the lifted system: M inputs per frame, the output at k Ts) it is linear and time-invariant. With G(w)
the plant's transfer function at Tu = Ts/M (w = exp(j 2 pi f Tu)), z = w^M and omega = exp(j 2 pi / M), the
lifted plant's input j is G's polyphase component

    P_j(z) = w^-j (1/M) sum_l omega^(-l j) G(w omega^l),

i.e. G at f and at its images f + l / Ts, which the PES-rate sampling folds onto f. The command held over the whole
sample (every u_j the same, as the controller's input excitation adds it) sees P = sum_j P_j. An excitation r at
the fast rate itself (a different value each half-sample, spectrum R(w)) reaches the PES as

    y = S(z) (1/M) sum_l G(w omega^l) R(w omega^l)

with S the PES-rate sensitivity: the aliasing terms l != 0 mix the excitation's components at f and at its images,
so y / R at the fast rate is not G. Only a fast-rate excitation with no power at the images (none above the PES
Nyquist frequency, M = 2) reads G(w) / M off the PES; the held one reads P.
"""
from __future__ import annotations

import math

import control
import numpy as np


def images(fast: control.LTI, frequency: np.ndarray, factor: int) -> np.ndarray:
    """G(w omega^l) for l = 0 .. factor-1 at each frame-rate frequency [Hz] (shape (factor, len(frequency))): the
    fast-rate response at f and at the images the PES-rate sampling folds onto it (f + l / Ts)."""
    if factor < 1:
        raise ValueError(f"factor must be >= 1, got {factor}")
    tu = float(fast.dt)
    if not tu > 0.0:
        raise ValueError("the fast-rate plant must be discrete (dt > 0)")
    w = np.exp(2j * math.pi * np.asarray(frequency, float) * tu)
    omega = np.exp(2j * math.pi * np.arange(factor) / factor)
    return np.array([np.asarray(fast(w * o)).reshape(-1) for o in omega])


def polyphase_inputs(fast: control.LTI, frequency: np.ndarray, factor: int) -> np.ndarray:
    """P_j(z), z = exp(j 2 pi f factor Tu), of the lifted plant (input j applied over [k Ts + j Tu, k Ts + (j+1) Tu),
    output at k Ts), from the fast-rate SISO plant ``fast`` (dt = Tu): shape (factor, len(frequency))."""
    g = images(fast, frequency, factor)
    w = np.exp(2j * math.pi * np.asarray(frequency, float) * float(fast.dt))
    omega = np.exp(2j * math.pi * np.arange(factor) / factor)
    return np.array([w ** (-j) * np.sum(omega[:, None] ** (-j) * g, axis=0) / factor for j in range(factor)])


def held_input(fast: control.LTI, frequency: np.ndarray, factor: int) -> np.ndarray:
    """The plant seen by a command held over the whole PES sample: sum_j P_j."""
    return np.sum(polyphase_inputs(fast, frequency, factor), axis=0)


def fast_excitation_to_output(fast: control.LTI, frequency: np.ndarray, factor: int,
                              excitation_images: np.ndarray) -> np.ndarray:
    """(1/M) sum_l G(w omega^l) R(w omega^l): the open-loop PES-rate output of a fast-rate excitation whose spectrum at
    the images is ``excitation_images`` (shape (factor, len(frequency))); times S(z) in the closed loop."""
    return np.sum(images(fast, frequency, factor) * excitation_images, axis=0) / factor
