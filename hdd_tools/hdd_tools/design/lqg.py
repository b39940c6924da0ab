"""LQG / H2 design on the benchmark's model (design.models), with the mid-sample error in the cost.

Cost per sample:  q_sampled z_s^2 + q_mid z_m^2 + r_u |u|^2  (z_s: the sampled true error C x; z_m: the error at
the half-sample, Cz_mid x + Dz_mid u; u: the two half-sample commands [A]). The estimator is the steady-state
Kalman filter of the same model with the current PES (x_k|k), so the controller has a direct feed-through:

    x^_k|k   = x^ + L (pes - C x^)          (x^ = x^_k|k-1, the controller's state)
    u_k      = -K x^_k|k
    x^+      = (A - B K) x^_k|k

Assumptions (docs/workbench.md): the design plant is one variation's exact discrete model (nominal unless
given); the disturbances are the benchmark's stochastic ones (force, flutter, sensor noise) with their true
levels; the RRO is left to the add-on peak filters (rro_peaks.py) or ignored; no saturation (the benchmark has none).
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import scipy.linalg

from hdd_common.lti import StateSpace
from hdd_plant_pkg.benchmark.parameter_sets import SAMPLE_TIME
from hdd_tools.design.models import AugmentedModel


@dataclass(frozen=True)
class LqgWeights:
    """Cost weights: sampled error [1/track^2], mid-sample error [1/track^2], command [1/A^2]."""

    q_sampled: float = 1.0
    q_mid: float = 1.0
    r_u: float = 1e3


def lqr_gain(model: AugmentedModel, weights: LqgWeights) -> np.ndarray:
    """K (m, n) of the cost with the mid-sample cross term (DARE with S = q_mid Cm' Dm)."""
    A, B, C, Cm, Dm = model.A, model.B, model.C, model.mid_C, model.mid_D
    Q = weights.q_sampled * C.T @ C + weights.q_mid * Cm.T @ Cm
    R = weights.r_u * np.eye(B.shape[1]) + weights.q_mid * Dm.T @ Dm
    S = weights.q_mid * Cm.T @ Dm
    P = scipy.linalg.solve_discrete_are(A, B, Q, R, s=S)
    return np.linalg.solve(R + B.T @ P @ B, B.T @ P @ A + S.T)


def kalman_predictor(model: AugmentedModel) -> tuple[np.ndarray, np.ndarray]:
    """(P, L): the predictor covariance P = cov(x - x^_k|k-1) and the current-estimator gain L = P C' / (C P C' + V)."""
    A, C = model.A, model.C
    Qw = model.G @ model.W @ model.G.T
    P = scipy.linalg.solve_discrete_are(A.T, C.T, Qw, np.array([[model.V]]))
    L = P @ C.T / (float((C @ P @ C.T)[0, 0]) + model.V)
    return P, L


def innovation_std(model: AugmentedModel) -> float:
    """std of the PES's one-step prediction error [track]: no controller can make the sampled PES smaller (its
    3 sigma, x 100, is the H2 limit in % of track)."""
    P, _ = kalman_predictor(model)
    return math.sqrt(float((model.C @ P @ model.C.T)[0, 0]) + model.V)


def h2_limit_percent(model: AugmentedModel) -> float:
    """The H2 limit: 3 sigma of the PES's one-step prediction error, in % of the track pitch."""
    return 300.0 * innovation_std(model)


def lqg_controller(model: AugmentedModel, weights: LqgWeights) -> StateSpace:
    """The LQG controller from the PES [track] to (u_0, u_1) [A] at Ts (the current estimator above)."""
    K = lqr_gain(model, weights)
    _, L = kalman_predictor(model)
    n = model.A.shape[0]
    closed = model.A - model.B @ K
    update = np.eye(n) - L @ model.C
    return StateSpace(closed @ update, closed @ L, -K @ update, -K @ L, SAMPLE_TIME)
