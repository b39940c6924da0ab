"""Compiled per-sample kernels of the RBF feedforward (hdd_common.jit; nn.py runs them when numba does).

They reproduce, operation for operation, what the numpy expressions of nn.py compute on this platform, so
switching between the two changes no bit of any trajectory:

* ``np.einsum("ij,ij->i", d, d)`` for 3-D inputs runs numpy's baseline (SSE, 2 double lanes, multiply then
  add, no FMA) ``sum_of_products_contig_contig_outstride0_two`` loop: lane 0 takes d0 and d2, lane 1 takes d1
  (the missing fourth element is loaded as 0), then lane 0 + lane 1, added to the zeroed output:
  ``0.0 + ((d0*d0 + d2*d2) + d1*d1)`` (the leading 0.0 changes nothing: a sum of squares is never -0.0).
* ``float(w @ sigma)`` is numpy's ``DOUBLE_dot``: ``0.0 + cblas_ddot(n, w, 1, sigma, 1)``. OpenBLAS' x86-64
  ddot (Haswell/Zen kernel, picked on this AVX2 machine) runs its 16-wide block kernel on the first n & -16
  elements: four 4-lane FMA accumulators starting at 0, so with a single block (16 <= n < 32) each lane holds
  one product; the lanes are folded as (upper half + lower half) per accumulator, acc0+acc1, acc2+acc3, their
  sum, then the two remaining lanes (haddpd). The other elements follow one by one, multiply then add.
  For n >= 32 the accumulators would take fused multiply-adds, which plain arithmetic cannot reproduce, so
  :func:`blas_dot_order_supported` is False there and nn.py keeps numpy for those (neurons >= 4) networks.
* ``np.exp`` is libm's exp on a machine without AVX-512, as math.exp (CPython and numba alike).

:func:`matches_numpy` checks all of that against numpy itself on random data (nn.py uses the kernels only when
it holds), so another BLAS kernel or numpy build makes the code fall back rather than drift.
"""
from __future__ import annotations

import functools
import math

import numpy as np

from hdd_common.jit import jit

BLOCK = 16  # OpenBLAS ddot block length (4 AVX2 registers x 4 doubles)


def blas_dot_order_supported(n: int) -> bool:
    """True when :func:`blas_dot` reproduces ``float(a @ b)`` for length n (at most one 16-element block)."""
    return 0 <= n < 2 * BLOCK


@jit
def blas_dot(a, b):  # type: ignore[no-untyped-def]
    """float(a @ b) for 1-D float64 arrays of equal length n < 32, in OpenBLAS' summation order."""
    n = a.shape[0]
    dot = 0.0
    i = 0
    if n >= 16:
        # One block: lane j of accumulator r holds a[4r+j]*b[4r+j] (an FMA into 0: the rounded product).
        h0 = (a[0] * b[0] + a[2] * b[2]) + (a[4] * b[4] + a[6] * b[6])
        h1 = (a[1] * b[1] + a[3] * b[3]) + (a[5] * b[5] + a[7] * b[7])
        h2 = (a[8] * b[8] + a[10] * b[10]) + (a[12] * b[12] + a[14] * b[14])
        h3 = (a[9] * b[9] + a[11] * b[11]) + (a[13] * b[13] + a[15] * b[15])
        dot = (h0 + h2) + (h1 + h3)
        i = 16
    while i < n:
        dot += b[i] * a[i]
        i += 1
    return 0.0 + dot


@jit
def rbf_features(centres, inv_two_w2, x0, x1, x2, out):  # type: ignore[no-untyped-def]
    """out = [1, exp(-||x - c_i||^2 inv_two_w2) ...] for the (L, 3) centres, in nn.RbfNetwork's numpy order."""
    out[0] = 1.0
    for i in range(centres.shape[0]):
        d0 = centres[i, 0] - x0
        d1 = centres[i, 1] - x1
        d2 = centres[i, 2] - x2
        out[i + 1] = math.exp(-(0.0 + ((d0 * d0 + d2 * d2) + d1 * d1)) * inv_two_w2)


# Layout of nn_step's work vector (an NnFeedforward's own): the scalars (one array costs less to pass than seven
# floats), then a one-entry cache of sigma: after a step the reference, hence x, stays the same every sample and
# the L exps need not be redone (same values either way).
W_SCALE_Q, W_SCALE_V, W_SCALE_A, W_INV_TWO_W2, W_TE, W_GAIN, W_KAPPA, W_CACHED, W_X0, W_X1, W_X2, W_SIGMA = range(12)


def work_vector(size: int) -> np.ndarray:
    """A zeroed nn_step work vector for networks of ``size`` weights (sigma cache empty)."""
    return np.zeros(W_SIGMA + size)


@jit
def nn_step(centres, work, w, w_next, qd, qd_dot, qd_ddot, e2, f_hat):  # type: ignore[no-untyped-def]
    """One NnFeedforward sample: fill w_next = W_{k+1} from w = W_k; return (F_hat_{k+1}, W_k . W_k).

    x = (qd/s_q, qd'/s_v, qd''/s_a), sigma = rbf_features(x), F_hat_{k+1} = F_hat_k + Te (W_k . sigma),
    W_{k+1} = W_k + (Te K) (sigma e2 - kappa W_k), each element as numpy computes it; work as W_* above.
    """
    n = w.shape[0]
    sigma = work[W_SIGMA:W_SIGMA + n]
    x0 = qd / work[W_SCALE_Q]
    x1 = qd_dot / work[W_SCALE_V]
    x2 = qd_ddot / work[W_SCALE_A]
    if not (work[W_CACHED] != 0.0 and x0 == work[W_X0] and x1 == work[W_X1] and x2 == work[W_X2]):
        rbf_features(centres, work[W_INV_TWO_W2], x0, x1, x2, sigma)
        work[W_CACHED] = 1.0
        work[W_X0] = x0
        work[W_X1] = x1
        work[W_X2] = x2
    te = work[W_TE]
    f_next = f_hat + te * blas_dot(w, sigma)
    ww = blas_dot(w, w)
    c = te * work[W_GAIN]
    kappa = work[W_KAPPA]
    for i in range(n):
        w_next[i] = w[i] + c * (sigma[i] * e2 - kappa * w[i])
    return f_next, ww


@functools.lru_cache(maxsize=None)
def matches_numpy(n: int, trials: int = 64) -> bool:
    """Whether the kernels give numpy's bits for networks with n weights, checked on random data."""
    if not blas_dot_order_supported(n):
        return False
    rng = np.random.default_rng(20240607 + n)
    centres = rng.uniform(-1.5, 1.5, size=(max(n - 1, 0), 3))
    inv_two_w2 = 1.0 / (2.0 * 0.5 * 0.5)
    out = np.empty(n)
    for _ in range(trials):
        a = rng.normal(size=n) * 10.0 ** rng.uniform(-4.0, 4.0, size=n)
        b = rng.uniform(0.0, 1.0, size=n) * 10.0 ** rng.uniform(-3.0, 3.0, size=n)
        if blas_dot(a, b) != float(a @ b) or blas_dot(a, a) != float(a @ a):
            return False
        x = rng.normal(size=3) * 10.0 ** rng.uniform(-2.0, 0.5, size=3)
        d = centres - x
        ref = np.empty(n)
        ref[0] = 1.0
        ref[1:] = np.exp(-np.einsum("ij,ij->i", d, d) * inv_two_w2)
        rbf_features(centres, inv_two_w2, float(x[0]), float(x[1]), float(x[2]), out)
        if out.tobytes() != ref.tobytes():
            return False
    return True
