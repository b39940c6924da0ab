"""Desired head trajectory qd(t) with analytic first and second derivatives."""

from __future__ import annotations

import math
from dataclasses import dataclass, field

from hdd_common.jit import jit

REFERENCE_TYPES = ("step", "sine")


@jit
def reference_at(kind: int, target: float, step_time: float, amplitude: float, w: float, aw: float, maww: float,
                 t: float) -> tuple[float, float, float]:
    """(qd, qd', qd'') at t for kind = REFERENCE_TYPES.index(name): the one implementation (Reference, kernels).

    w = 2 pi f, aw = a w and maww = -a w w are precomputed (Reference does it)."""
    if kind == 0:
        return (target if t >= step_time else 0.0), 0.0, 0.0
    s = math.sin(w * t)
    return amplitude * s, aw * math.cos(w * t), maww * s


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

    @property
    def code(self) -> int:
        """Index of ``kind`` in REFERENCE_TYPES (what reference_at takes)."""
        return REFERENCE_TYPES.index(self.kind)

    def kernel_arguments(self) -> tuple[int, float, float, float, float, float, float]:
        """reference_at's arguments before t."""
        return self.code, self.target, self.step_time, self.amplitude, self._w, self._aw, self._maww

    def at(self, t: float) -> tuple[float, float, float]:
        """(qd, qd_dot, qd_ddot) at time t."""
        return reference_at(*self.kernel_arguments(), t)

    __call__ = at
