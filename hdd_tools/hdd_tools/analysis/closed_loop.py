"""The benchmark loop in closed form: one plant variation with a controller (PES -> commands), scored from
steady-state covariances and the periodic RRO's steady response, without simulation.

    pes  = Cp xp + d_f + d_rro + v;   u = controller(pes);   xp+ = Ap xp + Bp (u + w_force)
NRPE 3 sigma: 3 sqrt(var(pes)) of the stochastic part (force, flutter, sensor); mid-sample 3 sigma: the same of
the half-sample true error (head position at k Ts + Ts/2 plus the flutter of sample k, no sensor noise); RPE p-p:
p-p of the RRO's periodic response S r over one revolution (S: the loop's sensitivity from an output disturbance
to the PES, at the 220 harmonics of the spindle). In % of the track pitch.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import scipy.linalg

from hdd_common.lti import StateSpace
from hdd_tools.design.models import DisturbanceModel, PlantModel


@dataclass(frozen=True)
class LoopScore:
    stable: bool
    spectral_radius: float
    nrpe_3sigma: float
    mid_3sigma: float
    rpe_pp: float
    u_rms: float  # rms of the stochastic part of u_0 [A]


@dataclass(frozen=True)
class ClosedLoop:
    """x = (xp, xf, xc); inputs w = (w_force (m), w_flutter (q), v); outputs pes, mid error, u (m)."""

    A: np.ndarray
    Bw: np.ndarray
    W: np.ndarray
    C_pes: np.ndarray
    D_pes: np.ndarray
    C_mid: np.ndarray
    D_mid: np.ndarray
    C_u: np.ndarray
    D_u: np.ndarray


def closed_loop(plant: PlantModel, dist: DisturbanceModel, controller: StateSpace) -> ClosedLoop:
    P, F, K = plant.lifted, dist.flutter, controller
    n_p, n_f, n_c, m, q = P.num_states, F.num_states, K.num_states, P.num_inputs, F.num_inputs
    if K.num_outputs != m or K.num_inputs != 1:
        raise ValueError(f"controller must map the PES to {m} commands, has {K.num_inputs} -> {K.num_outputs}")
    n, nw = n_p + n_f + n_c, m + q + 1
    # pes = Cp xp + Cf xf + v
    C_pes = np.hstack([P.C, F.C, np.zeros((1, n_c))])
    D_pes = np.zeros((1, nw))
    D_pes[0, -1] = 1.0
    # u = Cc xc + Dc pes
    C_u = np.hstack([np.zeros((m, n_p + n_f)), K.C]) + K.D @ C_pes
    D_u = K.D @ D_pes
    A = np.zeros((n, n))
    Bw = np.zeros((n, nw))
    A[:n_p] = P.B @ C_u
    A[:n_p, :n_p] += P.A
    Bw[:n_p] = P.B @ D_u
    Bw[:n_p, :m] += P.B
    A[n_p:n_p + n_f, n_p:n_p + n_f] = F.A
    Bw[n_p:n_p + n_f, m:m + q] = F.B
    A[n_p + n_f:] = K.B @ C_pes
    A[n_p + n_f:, n_p + n_f:] += K.A
    Bw[n_p + n_f:] = K.B @ D_pes
    C_mid = np.hstack([plant.mid_C, F.C, np.zeros((1, n_c))]) + plant.mid_D @ C_u
    D_mid = plant.mid_D @ D_u
    W = np.diag([dist.force_std ** 2] * m + [1.0] * q + [dist.sensor_std ** 2])
    return ClosedLoop(A, Bw, W, C_pes, D_pes, C_mid, D_mid, C_u, D_u)


def lyapunov(A: np.ndarray, Q: np.ndarray) -> np.ndarray:
    """X = A X A' + Q, solved on the diagonally balanced A (the loop's states span many decades: tracks, tracks/s,
    amperes; unbalanced, the solution loses most of its digits)."""
    _, (scaling, _) = scipy.linalg.matrix_balance(A, permute=False, separate=True)
    Ab = A * (1.0 / scaling)[:, None] * scaling[None, :]
    Qb = Q * (1.0 / scaling)[:, None] * (1.0 / scaling)[None, :]
    Xb = scipy.linalg.solve_discrete_lyapunov(Ab, Qb, method="bilinear")
    return Xb * scaling[:, None] * scaling[None, :]


def sensitivity(loop: ClosedLoop, frequencies_hz: np.ndarray, sample_time: float) -> np.ndarray:
    """S(e^{j w Ts}): from an output disturbance (entering as the sensor noise does) to the PES."""
    z = np.exp(2j * math.pi * np.asarray(frequencies_hz) * sample_time)
    b = loop.Bw[:, -1]
    n = loop.A.shape[0]
    out = np.empty(len(z), dtype=complex)
    for i, zi in enumerate(z):
        out[i] = loop.C_pes[0] @ np.linalg.solve(zi * np.eye(n) - loop.A, b) + loop.D_pes[0, -1]
    return out


def periodic_response(loop: ClosedLoop, revolution: np.ndarray) -> np.ndarray:
    """The PES's steady periodic response to an output disturbance repeating ``revolution`` (one value a sample)."""
    N = len(revolution)
    R = np.fft.fft(revolution)
    # S at the N harmonics e^{j 2 pi k / N}: conjugate symmetric, so compute k = 0 .. N/2 and mirror
    half = N // 2 + 1
    S = sensitivity(loop, np.arange(half) / N, 1.0)
    full = np.empty(N, dtype=complex)
    full[:half] = S
    full[half:] = np.conj(S[1:N - half + 1][::-1])
    return np.real(np.fft.ifft(R * full))


def score(plant: PlantModel, dist: DisturbanceModel, controller: StateSpace,
          rro_revolution: np.ndarray | None = None) -> LoopScore:
    loop = closed_loop(plant, dist, controller)
    radius = float(np.max(np.abs(np.linalg.eigvals(loop.A))))
    if radius >= 1.0:
        return LoopScore(False, radius, math.inf, math.inf, math.inf, math.inf)
    X = lyapunov(loop.A, loop.Bw @ loop.W @ loop.Bw.T)

    def var(C: np.ndarray, D: np.ndarray) -> np.ndarray:
        # a loop with a pole near |z| = 1 leaves the Lyapunov solution ill-conditioned: never below 0
        return np.maximum(C @ X @ C.T + D @ loop.W @ D.T, 0.0)

    nrpe = 300.0 * math.sqrt(float(var(loop.C_pes, loop.D_pes)[0, 0]))
    mid = 300.0 * math.sqrt(float(var(loop.C_mid, loop.D_mid)[0, 0]))
    u_rms = math.sqrt(float(var(loop.C_u, loop.D_u)[0, 0]))
    rpe = math.nan
    if rro_revolution is not None:
        rpe = 100.0 * float(np.ptp(periodic_response(loop, np.asarray(rro_revolution, float))))
    return LoopScore(True, radius, nrpe, mid, rpe, u_rms)
