"""LuGre friction model (standard form; the paper's eq. 4 is garbled).

F = s0 z + s1 z' + s2 v,  z' = v - s0 |v| z / g(v),  g(v) = fc + (fs - fc) exp(-(v/vs)^2).
An optional position-dependent ripple scales the whole force: F (1 + a sin(2 pi q / lambda)) (a = 0: none).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from hdd_common.jit import jit, jit_inline
from hdd_common.polynomial_exp import polynomial_exp


@jit_inline
def lugre_rates(v: float, z: float, sigma0: float, sigma1: float, sigma2: float, fc: float,
                fs_minus_fc: float, inv_vs: float) -> tuple[float, float]:
    """(z', F) at velocity v and deflection z: the one implementation of the model (plant, tests, tools).

    Takes fs - fc and 1/vs precomputed (the plant calls it 4 times per RK4 step); g(v) = fc + (fs - fc) exp(-r^2)
    with r = v * (1/vs)."""
    r = v * inv_vs
    z_dot = v - sigma0 * abs(v) * z / (fc + fs_minus_fc * polynomial_exp(-r * r))
    return z_dot, sigma0 * z + sigma1 * z_dot + sigma2 * v


@jit_inline
def friction_ripple_factor(q: float, amplitude: float, wavenumber: float) -> float:
    """1 + a sin(k q), k = 2 pi / lambda: the position-dependent factor of the friction force."""
    return 1.0 + amplitude * math.sin(wavenumber * q)


@jit
def lugre_steady_force(v: float, sigma2: float, fc: float, fs_minus_fc: float, inv_vs: float) -> float:
    """Steady-state friction at constant velocity v: g(v) sign(v) + s2 v (0 at v = 0); fs - fc, 1/vs precomputed."""
    if v == 0.0:
        return 0.0
    r = v * inv_vs
    return math.copysign(fc + fs_minus_fc * polynomial_exp(-r * r), v) + sigma2 * v


@dataclass(frozen=True, slots=True)
class LuGre:
    """LuGre parameters: stiffness s0 [N/m], micro-damping s1 [N s/m], viscous s2 [N s/m],
    stiction fs [N], Coulomb fc [N] (> 0), Stribeck velocity vs [m/s] (> 0)."""

    sigma0: float = 1e5
    sigma1: float = math.sqrt(1e5)
    sigma2: float = 0.4
    fs: float = 1.5
    fc: float = 1.0
    vs: float = 1e-3

    def g(self, v: float) -> float:
        """Stribeck curve g(v) [N]."""
        r = v * (1.0 / self.vs)
        return self.fc + (self.fs - self.fc) * polynomial_exp(-r * r)

    def rates(self, v: float, z: float) -> tuple[float, float]:
        """(z', F): bristle deflection rate [m/s] and friction force [N] (see lugre_rates)."""
        return lugre_rates(v, z, self.sigma0, self.sigma1, self.sigma2, self.fc, self.fs - self.fc,
                           1.0 / self.vs)

    def z_dot(self, v: float, z: float) -> float:
        """Bristle deflection rate z' [m/s]."""
        return self.rates(v, z)[0]

    def force(self, v: float, z: float) -> float:
        """Friction force F [N] at velocity v and deflection z."""
        return self.rates(v, z)[1]

    def steady_force(self, v: float) -> float:
        """Steady-state friction at constant velocity: g(v) sign(v) + s2 v (lugre_steady_force)."""
        return lugre_steady_force(v, self.sigma2, self.fc, self.fs - self.fc, 1.0 / self.vs)
