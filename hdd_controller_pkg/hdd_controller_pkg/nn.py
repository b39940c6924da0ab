"""RBF neural-network feedforward F_hat (paper eqs. 18-19), sampled with forward Euler.

sigma = [1, rbf_1 .. rbf_L] (bias neuron first), rbf_i = exp(-||x - c_i||^2 / (2 w^2)) on the
normalised desired state x = [qd/s_q, qd'/s_v, qd''/s_a].
W_{k+1} = W_k + Te K (sigma_k e2_k - kappa W_k);  F_hat_{k+1} = F_hat_k + Te W_k . sigma_k;
F_hat_0 = 0, W_0 = 0. (Eq. 18 makes the network estimate dFd/dt, hence F_hat is integrated.)

Choices (the paper gives no K, kappa, centres or widths):

* Centres: a regular grid of ``neurons`` points per axis over [-span, span]^3 (defaults 3 and
  1.0 -> 27 RBFs + bias = 28 weights). With the default scales both references stay inside the
  unit cube: a sine moves on the ellipse (sin, cos, -sin) and a step sits at (1, 0, 0).
  3 per axis is the coarsest grid that has a centre at 0 and at both extremes; more neurons
  cost time per sample without improving the 20 ms runs.
* Width w = 0.5 (normalised), half the grid spacing: neighbouring RBFs overlap
  (exp(-1/(2*0.25)) = 0.14 at the next centre), so sigma never vanishes on the trajectory.
* K = 5e6, kappa = 1e-4 (chosen by in-process runs at Te = 50 us, Table 1 step gains).
  The NN adds a second integration of e2 to the RISE integral, so K |sigma|^2 (|sigma|^2 ~ 2
  here) must stay well below (ks+1) a2^2 / 4 ~ 1e9. With these values the NN supplies 0.021 V
  of the ~0.09 V steady command after 20 ms of a 1 um step (~24 %, the RISE integral the
  rest), the step overshoot is 1.7 % (1.6 % with the NN off), |W| <= 6.2 over 100 ms, and the default sine
  tracking is unchanged. kappa = 0 lets F_hat ramp for ever (W stops moving but F_hat integrates
  W.sigma, the RISE integral cancelling it): 0.9 V after 100 ms at K = 5e6; kappa = 1e-4 stops
  that. Te K kappa (= 0.025) must be < 1 or the sampled leakage diverges (a parameter check).
"""

from __future__ import annotations

import itertools
import math

import numpy as np


def grid_centres(neurons: int, span: float, dims: int = 3) -> np.ndarray:
    """(neurons**dims, dims) grid over [-span, span]^dims (a single centre at 0 if neurons=1)."""
    if neurons < 1:
        raise ValueError(f"neurons must be >= 1, got {neurons}")
    axis = [0.0] if neurons == 1 else np.linspace(-span, span, neurons).tolist()
    return np.array(list(itertools.product(axis, repeat=dims)), dtype=float)


class RbfNetwork:
    """Gaussian RBF layer with a leading bias neuron."""

    def __init__(self, centres: np.ndarray, width: float) -> None:
        if not width > 0.0:
            raise ValueError(f"RBF width must be > 0, got {width!r}")
        self.centres = np.asarray(centres, dtype=float)
        self.width = width
        self._inv_two_w2 = 1.0 / (2.0 * width * width)
        self._out = np.empty(self.centres.shape[0] + 1)
        self._out[0] = 1.0
        self._cached_x: tuple[float, ...] | None = None
        self._cached = self._out

    @property
    def size(self) -> int:
        """Length of sigma (L + 1)."""
        return self._out.shape[0]

    def features(self, x: tuple[float, ...]) -> np.ndarray:
        """sigma(x) = [1, rbf_1(x) .. rbf_L(x)] (a fresh array)."""
        # One-entry cache: after a step the reference, hence x, is the same every sample (profiled: the RBF
        # evaluation was ~22% of a RISE-NN step). Same values, so trajectories stay bit-identical.
        if x == self._cached_x:
            return self._cached.copy()
        d = self.centres - np.asarray(x, dtype=float)
        out = self._out.copy()
        out[1:] = np.exp(-np.einsum("ij,ij->i", d, d) * self._inv_two_w2)
        self._cached_x, self._cached = x, out.copy()
        return out


class NnFeedforward:
    """Online-tuned RBF feedforward F_hat with scalar gain K (K = K I) and leakage kappa."""

    def __init__(
        self,
        network: RbfNetwork,
        sample_time: float,
        gain: float,
        kappa: float,
        scales: tuple[float, float, float],
    ) -> None:
        if min(scales) <= 0.0 or not all(math.isfinite(s) for s in scales):
            raise ValueError(f"NN input scales must be finite and > 0, got {scales}")
        self.network = network
        self.sample_time = sample_time
        self.gain = gain
        self.kappa = kappa
        self.scales = scales
        self.reset()

    def reset(self) -> None:
        """W = 0, F_hat = 0."""
        self.weights = np.zeros(self.network.size)
        self.last_weights = self.weights  # W_k of the latest update (what is reported)
        self.output = 0.0

    def inputs(self, qd: float, qd_dot: float, qd_ddot: float) -> tuple[float, float, float]:
        """Normalised NN input x."""
        sq, sv, sa = self.scales
        return (qd / sq, qd_dot / sv, qd_ddot / sa)

    def update(self, qd: float, qd_dot: float, qd_ddot: float, e2: float) -> float:
        """Return F_hat_k (and leave W_k in ``weights`` for reporting), then advance to k+1."""
        f_hat = self.output
        w = self.weights
        sigma = self.network.features(self.inputs(qd, qd_dot, qd_ddot))
        te = self.sample_time
        self.output = f_hat + te * float(w @ sigma)
        # New array (not in place) so a caller holding the W_k reported for this sample keeps it.
        self.weights = w + (te * self.gain) * (sigma * e2 - self.kappa * w)
        self.last_weights = w
        return f_hat
