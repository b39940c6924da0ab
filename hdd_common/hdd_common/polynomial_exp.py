"""e^x in plain float arithmetic, so that a loop over runs that calls it vectorises (libm's exp is a call LLVM
can only repeat lane by lane).

Cody-Waite reduction x = k ln 2 + r, |r| <= ln(2)/2 (ln 2 split in fdlibm's two parts), the degree-13 Taylor
polynomial of e^r (truncation error below 5e-18 relative) and the scale 2^k written into the exponent bits.
Measured against the exact value (long double) on 2M points of each of [-708, 709], [-30, 0], [-1, 1]: at most
0.99 ulp (libm's exp: 0.51 ulp); the tests check 1.0. It is IEEE adds and multiplies only, with no fused
multiply-add (numba does not contract), so it gives the same bits on every x86-64 CPU, compiled or interpreted,
scalar or in a vector lane. (glibc's exp, by contrast, picks an FMA variant on CPUs that have FMA.)

Range: results below 2^-1022 (x < -708.396) are flushed to 0.0 rather than made subnormal, and x above 709.09
(2^1023) gives inf although e^x is finite up to 709.78; NaN gives NaN.
"""
from __future__ import annotations

import math

import numpy as np

from hdd_common.jit import jit_inline

INV_LN2 = 1.4426950408889634
LN2_HI = 6.93147180369123816490e-01  # ln 2 = LN2_HI + LN2_LO; LN2_HI has 32 significant bits, so k LN2_HI is exact
LN2_LO = 1.90821492927058770002e-10
ROUND = 6755399441055744.0  # 1.5 * 2^52: (t + ROUND) - ROUND rounds |t| < 2^51 to the nearest integer
X_MIN = -708.3964185322641  # ln(2^-1022), the smallest normal result
X_MAX = 709.0895657128241  # ln(2^1023): 2^k must stay below the exponent field's inf
# The Taylor coefficients 1/i! of e^r.
C2, C3, C4, C5, C6, C7, C8, C9, C10, C11, C12, C13 = (1.0 / math.factorial(i) for i in range(2, 14))


@jit_inline
def polynomial_exp(x: float) -> float:
    """e^x to 1 ulp (see the module's docstring for the range)."""
    xc = x
    if xc < X_MIN:
        xc = X_MIN
    if xc > X_MAX:
        xc = X_MAX
    if xc != xc:  # NaN: compute on 0 and return the NaN below (a NaN has no integer k)
        xc = 0.0
    kf = (xc * INV_LN2 + ROUND) - ROUND
    r = (xc - kf * LN2_HI) - kf * LN2_LO
    # e^r = 1 + r + r^2 (c2 + c3 r + ... + c13 r^11), the bracket by Estrin's scheme: pairs, then powers r^2, r^4
    # combine them, so the dependent chain is ~4 multiply-adds long instead of Horner's 13.
    r2 = r * r
    r4 = r2 * r2
    s0 = (C2 + r * C3) + r2 * (C4 + r * C5)
    s1 = (C6 + r * C7) + r2 * (C8 + r * C9)
    s2 = (C10 + r * C11) + r2 * (C12 + r * C13)
    p = 1.0 + (r + r2 * (s0 + r4 * (s1 + r4 * s2)))
    scale = np.int64((np.int64(kf) + 1023) << 52).view(np.float64)  # 2^k, k in [-1022, 1023]
    y = p * scale
    if x < X_MIN:
        y = 0.0
    if x > X_MAX:
        y = np.inf
    if x != x:
        y = x
    return float(y)
