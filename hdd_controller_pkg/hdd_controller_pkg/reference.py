"""Desired head trajectory qd(t) with analytic first and second derivatives."""

from __future__ import annotations

import math
from dataclasses import dataclass

REFERENCE_TYPES = ("step", "sine")


@dataclass(frozen=True, slots=True)
class Reference:
    """step: qd = target for t >= step_time (else 0), derivatives 0 (the jump is not
    differentiated: the controller differentiates the measurement, not the error).
    sine: qd = amplitude sin(2 pi frequency t) [m] (paper Table 1: 2 sin(200 pi t) um)."""

    kind: str = "step"
    target: float = 1e-6
    step_time: float = 0.0
    amplitude: float = 2e-6
    frequency: float = 100.0

    def __post_init__(self) -> None:
        if self.kind not in REFERENCE_TYPES:
            raise ValueError(f"reference kind must be one of {', '.join(REFERENCE_TYPES)}")

    def __call__(self, t: float) -> tuple[float, float, float]:
        """(qd, qd_dot, qd_ddot) at time t."""
        if self.kind == "step":
            return (self.target if t >= self.step_time else 0.0), 0.0, 0.0
        w = 2.0 * math.pi * self.frequency
        s = math.sin(w * t)
        a = self.amplitude
        return a * s, a * w * math.cos(w * t), -a * w * w * s
