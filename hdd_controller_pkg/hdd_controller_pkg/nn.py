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

Per sample the compiled kernels of hdd_controller_pkg.kernels do the work (sigma, W . sigma, the W update, |W|)
in numpy's own summation order, so they give the numpy expressions' bits; the numpy expressions below remain
for what the kernels do not reproduce (networks of 32+ weights, i.e. neurons >= 4, another BLAS) and without numba.
"""

from __future__ import annotations

import itertools
import math

import numpy as np

from hdd_common.jit import ENABLED as _JIT_ENABLED
from hdd_controller_pkg import kernels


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
        self.centres = np.ascontiguousarray(centres, dtype=float)
        self.width = width
        self._inv_two_w2 = 1.0 / (2.0 * width * width)
        self._out = np.empty(self.centres.shape[0] + 1)
        self._out[0] = 1.0
        self._cached_x: tuple[float, ...] | None = None
        self._cached = self._out
        # Whether the compiled kernels do the per-sample work: when numba runs and they give numpy's bits here
        # (kernels.matches_numpy). Otherwise the numpy expressions (interpreted, numpy is the faster of the two).
        self.compiled: bool = _JIT_ENABLED and self.centres.shape[1:] == (3,) and kernels.matches_numpy(self.size)

    @property
    def size(self) -> int:
        """Length of sigma (L + 1)."""
        return self._out.shape[0]

    def features(self, x: tuple[float, ...]) -> np.ndarray:
        """sigma(x) = [1, rbf_1(x) .. rbf_L(x)] (a fresh array)."""
        # One-entry cache: after a step the reference, hence x, is the same every sample. Same values, so
        # trajectories stay bit-identical.
        if x == self._cached_x:
            return self._cached.copy()
        if self.compiled:
            out = np.empty(self.size)
            kernels.rbf_features(self.centres, self._inv_two_w2, float(x[0]), float(x[1]), float(x[2]), out)
        else:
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
        self._work = kernels.work_vector(network.size)  # nn_step's copy of the scalars below (kept by the setters)
        self._work[kernels.W_INV_TWO_W2] = network._inv_two_w2  # noqa: SLF001
        self.sample_time = sample_time
        self.gain = gain
        self.kappa = kappa
        self.scales = scales
        self.reset()

    @property
    def sample_time(self) -> float:
        """Te [s]."""
        return self._sample_time

    @sample_time.setter
    def sample_time(self, value: float) -> None:
        self._sample_time = value
        self._work[kernels.W_TE] = value

    @property
    def gain(self) -> float:
        """Adaptation gain K."""
        return self._gain

    @gain.setter
    def gain(self, value: float) -> None:
        self._gain = value
        self._work[kernels.W_GAIN] = value

    @property
    def kappa(self) -> float:
        """Leakage kappa."""
        return self._kappa

    @kappa.setter
    def kappa(self, value: float) -> None:
        self._kappa = value
        self._work[kernels.W_KAPPA] = value

    @property
    def scales(self) -> tuple[float, float, float]:
        """Input scales (s_q, s_v, s_a)."""
        return self._scales

    @scales.setter
    def scales(self, value: tuple[float, float, float]) -> None:
        self._scales = value
        self._work[kernels.W_SCALE_Q:kernels.W_SCALE_A + 1] = value

    def reset(self) -> None:
        """W = 0, F_hat = 0."""
        self.weights = np.zeros(self.network.size)
        self.last_weights = self.weights  # W_k of the latest update (what is reported)
        self.last_weight_norm = 0.0  # |W_k| of the latest update
        self.output = 0.0

    def inputs(self, qd: float, qd_dot: float, qd_ddot: float) -> tuple[float, float, float]:
        """Normalised NN input x."""
        sq, sv, sa = self.scales
        return (qd / sq, qd_dot / sv, qd_ddot / sa)

    def weight_norm(self, w: np.ndarray) -> float:
        """|w| = sqrt(w . w), summed as numpy's ``w @ w``."""
        if self.network.compiled:
            return math.sqrt(kernels.blas_dot(w, w))
        return math.sqrt(float(w @ w))

    def update(self, qd: float, qd_dot: float, qd_ddot: float, e2: float) -> float:
        """Return F_hat_k (and leave W_k in ``last_weights``, |W_k| in ``last_weight_norm``), then advance to k+1."""
        f_hat = self.output
        w = self.weights
        net = self.network
        # New array (not in place) so a caller holding the W_k reported for this sample keeps it.
        if net.compiled:
            w_next = np.empty(w.shape[0])
            self.output, ww = kernels.nn_step(net.centres, self._work, w, w_next, qd, qd_dot, qd_ddot, e2, f_hat)
            self.last_weight_norm = math.sqrt(ww)
        else:
            te = self._sample_time
            sigma = net.features(self.inputs(qd, qd_dot, qd_ddot))
            self.output = f_hat + te * float(w @ sigma)
            w_next = w + (te * self._gain) * (sigma * e2 - self._kappa * w)
            self.last_weight_norm = math.sqrt(float(w @ w))
        self.weights = w_next
        self.last_weights = w
        return f_hat
