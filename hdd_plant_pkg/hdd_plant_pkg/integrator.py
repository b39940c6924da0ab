"""Fixed-step classical Runge-Kutta (RK4) on a tuple state.

Fixed step (not adaptive) so a run is bit-reproducible and each sample costs the same.
"""

from __future__ import annotations

from collections.abc import Callable

State = tuple[float, ...]
Derivative = Callable[[float, State], State]


def rk4_step(f: Derivative, t: float, x: State, h: float) -> State:
    """One RK4 step of x' = f(t, x) from t to t + h."""
    half = 0.5 * h
    k1 = f(t, x)
    k2 = f(t + half, tuple(xi + half * ki for xi, ki in zip(x, k1)))
    k3 = f(t + half, tuple(xi + half * ki for xi, ki in zip(x, k2)))
    k4 = f(t + h, tuple(xi + h * ki for xi, ki in zip(x, k3)))
    sixth = h / 6.0
    return tuple(
        xi + sixth * (a + 2.0 * b + 2.0 * c + d) for xi, a, b, c, d in zip(x, k1, k2, k3, k4)
    )


def rk4_integrate(f: Derivative, t0: float, x: State, dt: float, substeps: int) -> State:
    """Integrate over [t0, t0 + dt) with ``substeps`` equal RK4 steps.

    Sub-step start times are t0 + j*h (not a running sum) so stage times do not drift.
    """
    if substeps < 1:
        raise ValueError(f"substeps must be >= 1, got {substeps}")
    h = dt / substeps
    for j in range(substeps):
        x = rk4_step(f, t0 + j * h, x, h)
    return x
