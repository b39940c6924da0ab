"""Proportional-derivative feedback u = Kp e1 + Kd e1' (the paper's comparison controller)."""

from __future__ import annotations

from dataclasses import dataclass


@dataclass(slots=True)
class PdFeedback:
    """Stateless PD law; the derivative comes from the caller's filtered difference."""

    kp: float
    kd: float

    def update(self, e1: float, e1_dot: float) -> float:
        """PD output [V]."""
        return self.kp * e1 + self.kd * e1_dot
