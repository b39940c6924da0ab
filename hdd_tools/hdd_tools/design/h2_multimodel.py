"""A multi-model H2 design: all the controller's matrices tuned by gradient descent (L-BFGS) for a smooth maximum
over a plant set of the H2 cost, from a stabilising start (an LQG of lqg.py).

For plant i the loop is x+ = (A0 + E K F) x + (B0 + E K Fw) w with K = [[Dc, Cc], [Bc, Ac]] the controller as one
matrix from (pes, xc) to (u, xc+). Its cost is J_i = var(pes) + q_mid var(mid-sample error) + r_u |u|^2 (steady
state, closed_loop.ClosedLoop's noise), and the gradient of each term is the classical one of an H2 norm:
with X = A X A' + B W B', Y = A' Y A + Cz' Cz,
    dJ/dK = 2 E' (Y A X F' + Y B W Fw') + 2 H' (Cz X F' + Dz W Fw')       (z = Cz x + Dz w, Cz = Cz0 + H K F)
The total is the p-norm (sum (w_i J_i)^p)^(1/p) (p = 8: close to the worst plant's weighted cost, smooth); a
step that makes any plant's loop unstable costs 1e6 (the search stays among controllers stable on every plant of
the set).

Assumptions (docs/workbench.md): the plants are known exactly (the plant set is the design's: what it has not
seen, it is not tuned for); the disturbances are the benchmark's stochastic ones; the
controller keeps the start's order; no RRO in the cost.
"""
from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
import scipy.optimize

from hdd_common.lti import StateSpace
from hdd_tools.analysis.closed_loop import lyapunov
from hdd_tools.design.models import DisturbanceModel, PlantModel


@dataclass(frozen=True)
class _LoopParts:
    A0: np.ndarray
    B0: np.ndarray
    E: np.ndarray
    F: np.ndarray
    Fw: np.ndarray
    W: np.ndarray
    outputs: tuple[tuple[np.ndarray, np.ndarray, np.ndarray, float], ...]  # (Cz0, Dz0, H, weight)


def _parts(plant: PlantModel, dist: DisturbanceModel, nc: int, q_mid: float, r_u: float) -> _LoopParts:
    P, Fl = plant.lifted, dist.flutter
    n_p, n_f, m, q = P.num_states, Fl.num_states, P.num_inputs, Fl.num_inputs
    n, nw = n_p + n_f + nc, m + q + 1
    A0 = np.zeros((n, n))
    A0[:n_p, :n_p], A0[n_p:n_p + n_f, n_p:n_p + n_f] = P.A, Fl.A
    B0 = np.zeros((n, nw))
    B0[:n_p, :m], B0[n_p:n_p + n_f, m:m + q] = P.B, Fl.B
    E = np.zeros((n, m + nc))
    E[:n_p, :m], E[n_p + n_f:, m:] = P.B, np.eye(nc)
    F = np.zeros((1 + nc, n))
    F[0, :n_p], F[0, n_p:n_p + n_f], F[1:, n_p + n_f:] = P.C[0], Fl.C[0], np.eye(nc)
    Fw = np.zeros((1 + nc, nw))
    Fw[0, -1] = 1.0
    W = np.diag([dist.force_std ** 2] * m + [1.0] * q + [dist.sensor_std ** 2])
    pes = (F[:1].copy(), Fw[:1].copy(), np.zeros((1, m + nc)), 1.0)
    mid_C0 = np.hstack([plant.mid_C, Fl.C, np.zeros((1, nc))])
    H_mid = np.hstack([plant.mid_D, np.zeros((1, nc))])
    mid = (mid_C0, np.zeros((1, nw)), H_mid, q_mid)
    H_u = np.hstack([np.eye(m), np.zeros((m, nc))])
    u = (np.zeros((m, n)), np.zeros((m, nw)), H_u, r_u)
    return _LoopParts(A0, B0, E, F, Fw, W, (pes, mid, u))


def _cost_and_gradient(K: np.ndarray, parts: _LoopParts) -> tuple[float, np.ndarray]:
    A = parts.A0 + parts.E @ K @ parts.F
    if np.max(np.abs(np.linalg.eigvals(A))) >= 1.0 - 1e-7:
        return math.inf, np.zeros_like(K)
    B = parts.B0 + parts.E @ K @ parts.Fw
    BWB = B @ parts.W @ B.T
    X = lyapunov(A, BWB)
    CzTCz = np.zeros_like(A)
    J, grad = 0.0, np.zeros_like(K)
    zs = []
    for Cz0, Dz0, H, weight in parts.outputs:
        Cz = Cz0 + H @ K @ parts.F
        Dz = Dz0 + H @ K @ parts.Fw
        J += weight * (float(np.trace(Cz @ X @ Cz.T)) + float(np.trace(Dz @ parts.W @ Dz.T)))
        CzTCz += weight * Cz.T @ Cz
        grad += 2.0 * weight * H.T @ (Cz @ X @ parts.F.T + Dz @ parts.W @ parts.Fw.T)
        zs.append((Cz, Dz))
    Y = lyapunov(A.T, CzTCz)
    grad += 2.0 * parts.E.T @ (Y @ A @ X @ parts.F.T + Y @ B @ parts.W @ parts.Fw.T)
    return J, grad


def _pack(controller: StateSpace) -> np.ndarray:
    return np.block([[controller.D, controller.C], [controller.B, controller.A]])


def _unpack(K: np.ndarray, m: int, dt: float) -> StateSpace:
    return StateSpace(K[m:, 1:], K[m:, :1], K[:m, 1:], K[:m, :1], dt)


def design(start: StateSpace, plants: Sequence[PlantModel], dist: DisturbanceModel, q_mid: float = 1.0,
           r_u: float = 0.0, p: float = 8.0, maxiter: int = 150, plant_weights: Sequence[float] | None = None
           ) -> tuple[StateSpace, list[float]]:
    """The tuned controller (PES -> u_0, u_1) and each plant's final cost J_i [track^2]. ``plant_weights``:
    each plant's cost is weighted in the p-norm (default 1: e.g. less than 1 for plants whose performance matters
    less than their stability)."""
    m, nc = start.num_outputs, start.num_states
    parts = [_parts(pl, dist, nc, q_mid, r_u) for pl in plants]
    w = np.ones(len(plants)) if plant_weights is None else np.asarray(plant_weights, float)
    shape = (m + nc, 1 + nc)
    scale = np.abs(_pack(start)) + 1e-12 * np.max(np.abs(_pack(start)))  # relative steps per entry
    x0 = _pack(start) / scale

    def objective(v: np.ndarray) -> tuple[float, np.ndarray]:
        K = v.reshape(shape) * scale
        costs, grads = [], []
        for part in parts:
            J, g = _cost_and_gradient(K, part)
            if not math.isfinite(J):
                return 1e6, np.zeros_like(v)
            costs.append(J)
            grads.append(g)
        c = w * np.array(costs)
        total = float(np.sum(c ** p) ** (1.0 / p))
        weights = w * (c / total) ** (p - 1.0)
        g = sum(wi * gi for wi, gi in zip(weights, grads))
        # scaled: cost in (3 sigma %)^2 units so L-BFGS sees O(1) numbers
        return total * 9e4, (g * scale).ravel() * 9e4

    result = scipy.optimize.minimize(objective, x0.ravel(), jac=True, method="L-BFGS-B",
                                     options={"maxiter": maxiter})
    K = result.x.reshape(shape) * scale
    final = [_cost_and_gradient(K, part)[0] for part in parts]
    return _unpack(K, m, start.dt), final
