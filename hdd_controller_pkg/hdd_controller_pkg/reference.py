"""Desired head trajectory qd(t) with analytic first and second derivatives."""

from __future__ import annotations

import math
from dataclasses import dataclass, field

REFERENCE_TYPES = ("step", "sine")

_sin, _cos = math.sin, math.cos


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
    # Products of the fields that every sample would repeat (derived, not parameters): w = 2 pi f, a w, -a w w.
    _w: float = field(init=False, repr=False, compare=False, default=0.0)
    _aw: float = field(init=False, repr=False, compare=False, default=0.0)
    _maww: float = field(init=False, repr=False, compare=False, default=0.0)

    def __post_init__(self) -> None:
        if self.kind not in REFERENCE_TYPES:
            raise ValueError(f"reference kind must be one of {', '.join(REFERENCE_TYPES)}")
        w = 2.0 * math.pi * self.frequency
        a = self.amplitude
        object.__setattr__(self, "_w", w)
        object.__setattr__(self, "_aw", a * w)
        object.__setattr__(self, "_maww", -a * w * w)

    def at(self, t: float) -> tuple[float, float, float]:
        """(qd, qd_dot, qd_ddot) at time t (``reference.at(t)`` is ``reference(t)``, minus the instance-call cost)."""
        if self.kind == "step":
            return (self.target if t >= self.step_time else 0.0), 0.0, 0.0
        w = self._w
        s = _sin(w * t)
        # a*s, (a*w)*cos(w t), ((-a*w)*w)*s: the roundings of a * w * cos(w * t) and -a * w * w * s
        return self.amplitude * s, self._aw * _cos(w * t), self._maww * s

    __call__ = at
