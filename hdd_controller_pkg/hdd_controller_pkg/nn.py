"""RBF neural-network feedforward F_hat (paper eqs. 18-19), sampled with forward Euler.

sigma = [1, rbf_1 .. rbf_L] (bias neuron first), rbf_i = exp(-||x - c_i||^2 / (2 w^2)) on the
normalised desired state x = [qd/s_q, qd'/s_v, qd''/s_a].
W_{k+1} = W_k + Te K (sigma_k e2_k - kappa W_k);  F_hat_{k+1} = F_hat_k + Te W_k . sigma_k;
F_hat_0 = 0, W_0 = 0. (Eq. 18 makes the network estimate dFd/dt, hence F_hat is integrated.)

Choices (the paper gives no K, kappa, centres or widths):

* Centres: a regular grid of ``neurons`` points per axis over [-span, span]^3 (defaults 3 and
  1.0 -> 27 RBFs + bias = 28 weights). With the default scales both references stay inside the
  unit cube: a sine moves on the ellipse (sin, cos, -sin) and a step sits at (1, 0, 0).
  3 per axis is the coarsest grid that has a centre at 0 and at both extremes.
* Width w = 0.5 (normalised), half the grid spacing: neighbouring RBFs overlap
  (exp(-1/(2*0.25)) = 0.14 at the next centre), so sigma never vanishes on the trajectory.
* K = 5e6, kappa = 1e-4 (chosen by in-process runs at Te = 50 us, Table 1 step gains).
  The NN adds a second integration of e2 to the RISE integral, so K |sigma|^2 (|sigma|^2 ~ 2
  here) must stay well below (ks+1) a2^2 / 4 ~ 1e9. kappa = 0 lets F_hat ramp for ever (W stops moving but F_hat
  integrates W.sigma, the RISE integral cancelling it); kappa = 1e-4 stops that. Te K kappa (= 0.025) must be < 1
  or the sampled leakage diverges (a parameter check).

The sums are plain left-to-right loops, the same on every CPU; numpy's ``@`` and ``einsum`` sum in
CPU-dependent orders, so a numpy reference agrees to rounding only (tests/unit/test_controller.py).
"""

from __future__ import annotations

import itertools

import numpy as np

from hdd_common.jit import jit, jit_inline
from hdd_common.polynomial_exp import polynomial_exp


def grid_centres(neurons: int, span: float, dims: int = 3) -> np.ndarray:
    """(neurons**dims, dims) grid over [-span, span]^dims (a single centre at 0 if neurons=1)."""
    if neurons < 1:
        raise ValueError(f"neurons must be >= 1, got {neurons}")
    axis = [0.0] if neurons == 1 else np.linspace(-span, span, neurons).tolist()
    return np.array(list(itertools.product(axis, repeat=dims)), dtype=float)


@jit
def rbf_features(centres, inv_two_w2: float, x0: float, x1: float, x2: float, out) -> None:
    """out = [1, exp(-||x - c_i||^2 inv_two_w2) ...] for the centres flattened as (c_1x, c_1y, c_1z, c_2x, ...).
    polynomial_exp (no libm call) and unsigned indices (no negative-index wraparound): the loop vectorises."""
    out[0] = 1.0
    for i in range(np.uint64(0), np.uint64(out.shape[0] - 1)):
        d0 = centres[np.uint64(3) * i] - x0
        d1 = centres[np.uint64(3) * i + np.uint64(1)] - x1
        d2 = centres[np.uint64(3) * i + np.uint64(2)] - x2
        out[i + np.uint64(1)] = polynomial_exp(-(d0 * d0 + d1 * d1 + d2 * d2) * inv_two_w2)


@jit_inline
def nn_features(p, s, row: int, centres_at: int, sigma_at: int, cache_at: int, size: int, inv_two_w2: float,
                x0: float, x1: float, x2: float) -> None:
    """sigma = s[row, sigma_at:][:size], the features of the centres p[row, centres_at:] at x, for run ``row`` of
    (runs, ...) arrays; s[row, cache_at:][:4] = (valid, x0, x1, x2) caches them: after a step the reference, hence
    x, stays the same every sample and the L exps need not be redone (same values either way)."""
    if not (s[row, cache_at] != 0.0 and x0 == s[row, cache_at + 1] and x1 == s[row, cache_at + 2]
            and x2 == s[row, cache_at + 3]):
        rbf_features(p[row, centres_at:centres_at + 3 * (size - 1)], inv_two_w2, x0, x1, x2,
                     s[row, sigma_at:sigma_at + size])
        s[row, cache_at] = 1.0
        s[row, cache_at + 1] = x0
        s[row, cache_at + 2] = x1
        s[row, cache_at + 3] = x2


@jit_inline
def nn_weight_step_rows(s, w_k, lo: int, hi: int, active, w_at: int, sigma_at: int, size: int, step_gain, kappa,
                        e2, w_sigma, ww) -> None:
    """The weights' sample step of the runs i in [lo, hi) of (runs, ...) arrays with active[i - lo] != 0, their
    features sigma given: copy W_k = s[i, w_at:w_at + size] into w_k[i], sum w_sigma[i - lo] = W_k . sigma and
    ww[i - lo] = W_k . W_k (each left to right from 0) and advance W_{k+1} = W_k + step_gain (sigma e2 - kappa W_k)
    in place (step_gain = Te K; step_gain, kappa, e2 indexed as w_sigma).

    Weight by weight over the runs, a loop LLVM vectorises when s and w_k hold the runs side by side (the engine's
    loop passes its blocks so): each run's sums are still its own, in its own order (the same bits)."""
    for i in range(lo, hi):
        w_sigma[i - lo] = 0.0
        ww[i - lo] = 0.0
    for j in range(size):
        for i in range(lo, hi):
            r = i - lo
            if active[r] != 0:
                wi = s[i, w_at + j]
                sg = s[i, sigma_at + j]
                w_sigma[r] += wi * sg
                ww[r] += wi * wi
                w_k[i, j] = wi
                s[i, w_at + j] = wi + step_gain[r] * (sg * e2[r] - kappa[r] * wi)


@jit_inline
def nn_update(p, s, w_k, row: int, centres_at: int, w_at: int, sigma_at: int, cache_at: int, size: int,
              inv_two_w2: float, x0: float, x1: float, x2: float, te: float, gain: float, kappa: float, e2: float,
              f_hat: float) -> tuple[float, float]:
    """One sample of the feedforward of run ``row`` of (runs, ...) arrays: copy W_k = s[row, w_at:w_at + size] into
    w_k[row], advance it to W_{k+1} in place and return (F_hat_{k+1}, W_k . W_k): nn_features, then
    nn_weight_step_rows on that one run (control_update_rows does the weights of a block's runs together)."""
    nn_features(p, s, row, centres_at, sigma_at, cache_at, size, inv_two_w2, x0, x1, x2)
    active = np.ones(1, dtype=np.int64)
    step_gain, kappa_row, e2_row = np.full(1, te * gain), np.full(1, kappa), np.full(1, e2)
    w_sigma, ww = np.empty(1), np.empty(1)
    nn_weight_step_rows(s, w_k, row, row + 1, active, w_at, sigma_at, size, step_gain, kappa_row, e2_row, w_sigma,
                        ww)
    return f_hat + te * w_sigma[0], ww[0]
