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


# Rows of the weights' step scratch, one column per run: whether its weights step this sample (1.0), Te K, kappa,
# e2, F_hat_k (kept there by control_update_rows_scratch), then the step's sums W_k . sigma and W_k . W_k.
NN_ACTIVE, NN_STEP_GAIN, NN_KAPPA, NN_E2, NN_F_HAT, NN_W_SIGMA, NN_WW = range(7)
NN_SCRATCH = 7


@jit_inline
def nn_weight_step_rows(s, w_k, lo: int, hi: int, scratch, w_at: int, sigma_at: int, size: int) -> None:
    """The weights' sample step of the runs i in [lo, hi) of (runs, ...) arrays with scratch[active, i - lo] != 0,
    their features sigma given: copy W_k = s[i, w_at:w_at + size] into w_k[i], sum scratch[w_sigma, i - lo] =
    W_k . sigma and scratch[ww, i - lo] = W_k . W_k (each left to right from 0) and advance W_{k+1} = W_k +
    step_gain (sigma e2 - kappa W_k) in place (step_gain = Te K, kappa, e2 from the scratch's rows).

    Weight by weight over the runs, a loop LLVM vectorises when s and w_k hold the runs side by side (the engine's
    loop passes its blocks so): each run's sums are still its own, in its own order (the same bits). An inactive
    run's values are computed too and dropped by a select, not skipped by a branch: a store under a branch keeps
    the loop scalar, and the values written back are the ones read, so a skipped run keeps its bits."""
    for i in range(lo, hi):
        scratch[NN_W_SIGMA, i - lo] = 0.0
        scratch[NN_WW, i - lo] = 0.0
    for j in range(size):
        for i in range(np.uint64(lo), np.uint64(hi)):
            r = i - np.uint64(lo)
            active = scratch[NN_ACTIVE, r] != 0.0
            wi = s[i, w_at + j]
            sg = s[i, sigma_at + j]
            w_sigma = scratch[NN_W_SIGMA, r]
            ww = scratch[NN_WW, r]
            step = wi + scratch[NN_STEP_GAIN, r] * (sg * scratch[NN_E2, r] - scratch[NN_KAPPA, r] * wi)
            scratch[NN_W_SIGMA, r] = w_sigma + wi * sg if active else w_sigma
            scratch[NN_WW, r] = ww + wi * wi if active else ww
            w_k[i, j] = wi if active else w_k[i, j]
            s[i, w_at + j] = step if active else wi


@jit_inline
def nn_update(p, s, w_k, row: int, centres_at: int, w_at: int, sigma_at: int, cache_at: int, size: int,
              inv_two_w2: float, x0: float, x1: float, x2: float, te: float, gain: float, kappa: float, e2: float,
              f_hat: float) -> tuple[float, float]:
    """One sample of the feedforward of run ``row`` of (runs, ...) arrays: copy W_k = s[row, w_at:w_at + size] into
    w_k[row], advance it to W_{k+1} in place and return (F_hat_{k+1}, W_k . W_k): nn_features, then
    nn_weight_step_rows on that one run (control_update_rows does the weights of a block's runs together)."""
    nn_features(p, s, row, centres_at, sigma_at, cache_at, size, inv_two_w2, x0, x1, x2)
    scratch = np.zeros((NN_SCRATCH, 1))
    scratch[NN_ACTIVE, 0] = 1.0
    scratch[NN_STEP_GAIN, 0] = te * gain
    scratch[NN_KAPPA, 0] = kappa
    scratch[NN_E2, 0] = e2
    nn_weight_step_rows(s, w_k, row, row + 1, scratch, w_at, sigma_at, size)
    return f_hat + te * scratch[NN_W_SIGMA, 0], scratch[NN_WW, 0]
