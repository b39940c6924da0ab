"""RISE feedback (paper eq. 16), sampled with a left-rectangle integral.

mu_k = (ks+1)(e2_k - e2_0) + I_k,  I_0 = 0,  I_{k+1} = I_k + Te ((ks+1) a2 e2_k + b1 sign(e2_k)) (with the chosen
anti-windup, anti_windup.py). Subtracting e2_0 makes mu_0 = 0 whatever the initial error (no initial kick).
"""

from __future__ import annotations

from hdd_common.jit import jit


@jit
def sign(x: float) -> float:
    """sign(x) in {-1, 0, 1}."""
    return 1.0 if x > 0.0 else (-1.0 if x < 0.0 else 0.0)


@jit
def rise_output(gain: float, e2: float, e2_0: float, integral: float) -> float:
    """mu_k = (ks+1)(e2_k - e2_0) + I_k, with gain = ks + 1."""
    return gain * (e2 - e2_0) + integral


@jit
def rise_rate(gain: float, alpha2: float, beta1: float, e2: float) -> float:
    """The integrand (ks+1) a2 e2_k + b1 sign(e2_k) of I."""
    return gain * alpha2 * e2 + beta1 * sign(e2)
