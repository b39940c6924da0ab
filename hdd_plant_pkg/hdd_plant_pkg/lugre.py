"""LuGre friction model (standard form; the paper's eq. 4 is garbled).

F = s0 z + s1 z' + s2 v,  z' = v - s0 |v| z / g(v),  g(v) = fc + (fs - fc) exp(-(v/vs)^2).
"""

from __future__ import annotations

import math
from dataclasses import dataclass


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
        r = v / self.vs
        return self.fc + (self.fs - self.fc) * math.exp(-r * r)

    def z_dot(self, v: float, z: float) -> float:
        """Bristle deflection rate z' [m/s]."""
        return v - self.sigma0 * abs(v) * z / self.g(v)

    def force(self, v: float, z: float) -> float:
        """Friction force F [N] at velocity v and deflection z."""
        return self.sigma0 * z + self.sigma1 * self.z_dot(v, z) + self.sigma2 * v

    def steady_force(self, v: float) -> float:
        """Steady-state friction at constant velocity: g(v) sign(v) + s2 v."""
        coulomb = 0.0 if v == 0.0 else math.copysign(self.g(v), v)
        return coulomb + self.sigma2 * v
