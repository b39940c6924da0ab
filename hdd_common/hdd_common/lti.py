"""Discrete linear time-invariant systems: the per-sample kernel, exact ZOH discretisation with an input delay, and
the lifting of a fast-rate system to a slow frame (multirate input or held input).

The kernels (``lti_output``, ``lti_state_update``, ``lti_step``, ``lti_simulate_into``) are scalar loops in the
numba subset of hdd_common.jit (floats, ints, 1-D/2-D float arrays, no numpy calls), so a batch engine can call
them per run and per sample and get the same bits compiled or interpreted. Each sum is a plain left-to-right loop
(state terms first, then input terms), so the result does not depend on how many runs share a batch.

The model-building functions (``discretize_zoh``, ``series``, ``lift_inputs``, ``lift_held_input``) use numpy and
scipy.linalg.expm; they run once per model, never per sample.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from hdd_common.jit import jit, jit_inline

FloatArray = NDArray[np.float64]


@dataclass(frozen=True)
class StateSpace:
    """x[k+1] = A x[k] + B u[k],  y[k] = C x[k] + D u[k], with sample time ``dt`` (0 = continuous-time)."""

    A: FloatArray
    B: FloatArray
    C: FloatArray
    D: FloatArray
    dt: float

    def __post_init__(self) -> None:
        for name in ("A", "B", "C", "D"):
            value = np.ascontiguousarray(np.atleast_2d(np.asarray(getattr(self, name), dtype=np.float64)))
            object.__setattr__(self, name, value)
        n, m, p = self.A.shape[0], self.B.shape[1], self.C.shape[0]
        if self.A.shape != (n, n) or self.B.shape != (n, m) or self.C.shape != (p, n) or self.D.shape != (p, m):
            raise ValueError(f"inconsistent state-space shapes A{self.A.shape} B{self.B.shape} "
                             f"C{self.C.shape} D{self.D.shape}")
        if not (math.isfinite(self.dt) and self.dt >= 0.0):
            raise ValueError(f"sample time must be finite and >= 0, got {self.dt!r}")

    @property
    def num_states(self) -> int:
        return int(self.A.shape[0])

    @property
    def num_inputs(self) -> int:
        return int(self.B.shape[1])

    @property
    def num_outputs(self) -> int:
        return int(self.C.shape[0])

    def scaled_input(self, gain: float) -> StateSpace:
        """The system driven by ``gain * u`` (B and D scaled)."""
        return StateSpace(self.A, self.B * gain, self.C, self.D * gain, self.dt)


# ---------------------------------------------------------------------------------------------------------------
# Per-sample kernels (numba subset)
# ---------------------------------------------------------------------------------------------------------------

@jit_inline
def affine_rows(M: FloatArray, N: FloatArray, x: FloatArray, x_row: int, u: FloatArray, u_row: int,
                out: FloatArray, out_row: int) -> None:
    """out[out_row] = M x[x_row] + N u[u_row] for 2-D (rows, ...) vectors and shared M, N: each row of the result
    summed left to right, state terms first (the one implementation of the sum; ``out`` must not be ``x``). Rows
    rather than views: a view made per run and sample costs an atomic reference count on an array a batch's
    threads share."""
    n = x.shape[1]
    m = u.shape[1]
    for i in range(out.shape[1]):
        acc = 0.0
        for j in range(n):
            acc += M[i, j] * x[x_row, j]
        for j in range(m):
            acc += N[i, j] * u[u_row, j]
        out[out_row, i] = acc


@jit_inline
def affine_map_row(M: FloatArray, N: FloatArray, x: FloatArray, u: FloatArray, out: FloatArray, row: int) -> None:
    """out[row] = M x[row] + N u[row] for stacked (runs, ...) vectors x, u, out and shared M, N (affine_rows)."""
    affine_rows(M, N, x, row, u, row, out, row)


@jit_inline
def stacked_affine_map_row(M: FloatArray, N: FloatArray, x: FloatArray, u: FloatArray, out: FloatArray, row: int,
                           u_row: int) -> None:
    """out[row] = M[row] x[row] + N[row] u[u_row] for stacked (runs, ...) matrices and vectors: affine_rows'
    sums, in its order, with a matrix per run."""
    n = x.shape[1]
    m = u.shape[1]
    for i in range(out.shape[1]):
        acc = 0.0
        for j in range(n):
            acc += M[row, i, j] * x[row, j]
        for j in range(m):
            acc += N[row, i, j] * u[u_row, j]
        out[row, i] = acc


@jit
def affine_map(M: FloatArray, N: FloatArray, x: FloatArray, u: FloatArray, out: FloatArray) -> None:
    """out = M x + N u (``out`` must not be ``x``): affine_rows on vectors of one row."""
    affine_rows(M, N, x.reshape(1, -1), 0, u.reshape(1, -1), 0, out.reshape(1, -1), 0)


@jit
def lti_output(C: FloatArray, D: FloatArray, x: FloatArray, u: FloatArray, y: FloatArray) -> None:
    """y = C x + D u, written into ``y``."""
    affine_map(C, D, x, u, y)


@jit
def lti_state_update(A: FloatArray, B: FloatArray, x: FloatArray, u: FloatArray, x_next: FloatArray) -> None:
    """x_next = A x + B u (``x_next`` must not be ``x``)."""
    affine_map(A, B, x, u, x_next)


@jit
def lti_step(A: FloatArray, B: FloatArray, C: FloatArray, D: FloatArray, x: FloatArray, u: FloatArray,
             x_next: FloatArray, y: FloatArray) -> float:
    """One sample: y = C x + D u and x_next = A x + B u. Returns y[0] (the output of a single-output system)."""
    lti_output(C, D, x, u, y)
    lti_state_update(A, B, x, u, x_next)
    return y[0]


@jit
def lti_simulate_into(A: FloatArray, B: FloatArray, C: FloatArray, D: FloatArray, x: FloatArray,
                      U: FloatArray, Y: FloatArray) -> None:
    """Run ``U.shape[0]`` samples from state ``x`` (updated in place to the final state): Y[k] = output at k."""
    n = x.shape[0]
    xr = x.reshape(1, -1)
    x_next = x.copy().reshape(1, -1)
    for k in range(U.shape[0]):  # lti_step's sums, on rows of U and Y (no view per sample)
        affine_rows(C, D, xr, 0, U, k, Y, k)
        affine_rows(A, B, xr, 0, U, k, x_next, 0)
        for i in range(n):
            xr[0, i] = x_next[0, i]


def simulate(sys: StateSpace, inputs: FloatArray, x0: FloatArray | None = None) -> FloatArray:
    """Outputs (N, p) of the discrete ``sys`` driven by ``inputs`` (N, m) or (N,) for one input, from x0 (or 0)."""
    U = np.ascontiguousarray(np.asarray(inputs, dtype=np.float64).reshape(len(inputs), -1))
    if U.shape[1] != sys.num_inputs:
        raise ValueError(f"inputs have {U.shape[1]} columns, the system has {sys.num_inputs} inputs")
    x = np.zeros(sys.num_states) if x0 is None else np.array(x0, dtype=np.float64)
    Y = np.empty((U.shape[0], sys.num_outputs))
    lti_simulate_into(sys.A, sys.B, sys.C, sys.D, x, U, Y)
    return Y


# ---------------------------------------------------------------------------------------------------------------
# Model building (numpy / scipy, once per model)
# ---------------------------------------------------------------------------------------------------------------

def _zoh_integrals(A: FloatArray, B: FloatArray, t: float) -> tuple[FloatArray, FloatArray]:
    """(e^{At}, int_0^t e^{As} ds B) from one exponential of the block matrix [[A, B], [0, 0]] t."""
    from scipy.linalg import expm

    n, m = B.shape
    block = np.zeros((n + m, n + m))
    block[:n, :n] = A
    block[:n, n:] = B
    e = expm(block * t)
    return e[:n, :n], e[:n, n:]


def discretize_zoh(cont: StateSpace, dt: float, input_delay: float = 0.0) -> StateSpace:
    """Exact discretisation of a continuous ``cont`` with a zero-order-held input delayed by ``input_delay``.

    With input_delay = l dt + tau (l integer, 0 <= tau < dt), u[k] acts on [k dt + l dt + tau, (k+1) dt + l dt +
    tau). Over one sample the state sees u[k-l-1] for tau seconds, then u[k-l] for dt - tau:
        x[k+1] = e^{A dt} x[k] + G1 u[k-l-1] + G0 u[k-l],
        G0 = int_0^{dt-tau} e^{As} ds B,   G1 = e^{A(dt-tau)} int_0^{tau} e^{As} ds B.
    The delayed inputs are extra states (l+1 of them when tau > 0, l when tau = 0), so the result is an ordinary
    state space with the plant's states first and D = 0 whenever there is a delay."""
    if cont.dt != 0.0:
        raise ValueError("discretize_zoh expects a continuous-time system (dt = 0)")
    if not (math.isfinite(dt) and dt > 0.0):
        raise ValueError(f"sample time must be finite and > 0, got {dt!r}")
    if not (math.isfinite(input_delay) and input_delay >= 0.0):
        raise ValueError(f"input delay must be finite and >= 0, got {input_delay!r}")
    A, B, C, D = cont.A, cont.B, cont.C, cont.D
    n, m = B.shape
    whole = int(math.floor(input_delay / dt + 1e-12))
    tau = input_delay - whole * dt
    if tau < 1e-12 * dt:
        tau = 0.0
    phi, gamma_full = _zoh_integrals(A, B, dt)
    if tau == 0.0:
        delayed_inputs = [gamma_full]  # coefficient of u[k - whole]
    else:
        phi_rest, g0 = _zoh_integrals(A, B, dt - tau)
        _, gamma_tau = _zoh_integrals(A, B, tau)
        delayed_inputs = [g0, phi_rest @ gamma_tau]  # coefficients of u[k - whole], u[k - whole - 1]
    num_buffers = whole + len(delayed_inputs) - 1  # stored past inputs u[k-1] ... u[k-num_buffers]
    if num_buffers == 0:
        return StateSpace(phi, gamma_full, C, D, dt)
    size = n + num_buffers * m
    Ad = np.zeros((size, size))
    Bd = np.zeros((size, m))
    Ad[:n, :n] = phi
    for lag, coefficient in zip(range(whole, whole + len(delayed_inputs)), delayed_inputs):
        if lag == 0:
            Bd[:n, :] = coefficient
        else:
            Ad[:n, n + (lag - 1) * m:n + lag * m] = coefficient
    Bd[n:n + m, :] = np.eye(m)  # buffer 1 <- u[k]
    for lag in range(2, num_buffers + 1):  # buffer lag <- buffer lag-1
        Ad[n + (lag - 1) * m:n + lag * m, n + (lag - 2) * m:n + (lag - 1) * m] = np.eye(m)
    if np.any(D != 0.0):
        raise ValueError("a delayed input with a direct feed-through D != 0 is not supported")
    Cd = np.zeros((C.shape[0], size))
    Cd[:, :n] = C
    return StateSpace(Ad, Bd, Cd, np.zeros_like(D), dt)


def series(first: StateSpace, second: StateSpace) -> StateSpace:
    """``second`` driven by the output of ``first`` (MATLAB's second * first); first's states come first."""
    if first.dt != second.dt:
        raise ValueError(f"series of systems with different sample times {first.dt} and {second.dt}")
    if first.num_outputs != second.num_inputs:
        raise ValueError(f"series: {first.num_outputs} outputs into {second.num_inputs} inputs")
    n1, n2 = first.num_states, second.num_states
    A = np.zeros((n1 + n2, n1 + n2))
    A[:n1, :n1] = first.A
    A[n1:, :n1] = second.B @ first.C
    A[n1:, n1:] = second.A
    B = np.vstack([first.B, second.B @ first.D])
    C = np.hstack([second.D @ first.C, second.C])
    D = second.D @ first.D
    return StateSpace(A, B, C, D, first.dt)


def _check_factor(factor: int) -> None:
    if isinstance(factor, bool) or not isinstance(factor, int) or factor < 1:
        raise ValueError(f"lifting factor must be an integer >= 1, got {factor!r}")


def lift_inputs(fast: StateSpace, factor: int) -> StateSpace:
    """The fast-rate system seen over frames of ``factor`` samples: inputs (u[0], ..., u[factor-1]) applied in
    turn within the frame, outputs sampled at the start of the frame (a multirate input, single-rate output):
        x[K+1] = A^f x[K] + sum_j A^{f-1-j} B u_j,   y[K] = C x[K] + D u_0."""
    _check_factor(factor)
    A, B, C, D = fast.A, fast.B, fast.C, fast.D
    n, m = B.shape
    powers = [np.eye(n)]
    for _ in range(factor):
        powers.append(A @ powers[-1])
    Bl = np.hstack([powers[factor - 1 - j] @ B for j in range(factor)])
    Dl = np.hstack([D] + [np.zeros_like(D)] * (factor - 1))
    return StateSpace(powers[factor], Bl, C, Dl, fast.dt * factor)


def lift_held_input(fast: StateSpace, factor: int) -> StateSpace:
    """The fast-rate system over frames of ``factor`` samples with its input held for the whole frame (a ZOH
    up-sampler in front): one input, outputs (y[0], ..., y[factor-1]) at the fast instants of the frame."""
    _check_factor(factor)
    A, B, C, D = fast.A, fast.B, fast.C, fast.D
    n = A.shape[0]
    state_from_x = [np.eye(n)]  # x_i = A^i x + S_i B u, S_i = sum_{j<i} A^j
    state_from_u = [np.zeros_like(B)]
    for _ in range(factor):
        state_from_x.append(A @ state_from_x[-1])
        state_from_u.append(A @ state_from_u[-1] + B)
    Cl = np.vstack([C @ state_from_x[i] for i in range(factor)])
    Dl = np.vstack([C @ state_from_u[i] + D for i in range(factor)])
    return StateSpace(state_from_x[factor], state_from_u[factor], Cl, Dl, fast.dt * factor)
