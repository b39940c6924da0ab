"""Proportional-derivative feedback u = Kp e1 + Kd e1' (the paper's comparison controller)."""

from __future__ import annotations

from hdd_common.jit import jit


@jit
def pd_law(kp: float, kd: float, e1: float, e1_dot: float) -> float:
    """PD output [V]; the derivative is the caller's filtered difference."""
    return kp * e1 + kd * e1_dot
