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


Derivative3 = Callable[[float, float, float, float], tuple[float, float, float]]


def rk4_integrate3(
    f: Derivative3, t0: float, x: tuple[float, float, float], dt: float, substeps: int
) -> tuple[float, float, float]:
    """Same arithmetic as :func:`rk4_integrate` unrolled for a 3-state f(t, a, b, c).

    The plant's hot path: unrolling avoids the tuple/zip overhead (about 2x faster per sample).
    """
    if substeps < 1:
        raise ValueError(f"substeps must be >= 1, got {substeps}")
    h = dt / substeps
    half = 0.5 * h
    sixth = h / 6.0
    a, b, c = x
    for j in range(substeps):
        t = t0 + j * h
        a1, b1, c1 = f(t, a, b, c)
        a2, b2, c2 = f(t + half, a + half * a1, b + half * b1, c + half * c1)
        a3, b3, c3 = f(t + half, a + half * a2, b + half * b2, c + half * c2)
        a4, b4, c4 = f(t + h, a + h * a3, b + h * b3, c + h * c3)
        a = a + sixth * (a1 + 2.0 * a2 + 2.0 * a3 + a4)
        b = b + sixth * (b1 + 2.0 * b2 + 2.0 * b3 + b4)
        c = c + sixth * (c1 + 2.0 * c2 + 2.0 * c3 + c4)
    return (a, b, c)
