"""Anti-windup of a sampled integrator (RISE's integral, the PID's I term), as control_toolbox's PID offers them.

I_{k+1} = I_k + Te r_k is the plain left-rectangle integral of the integrand r_k. With the command u_raw and its
saturated value u_sat = sat(u_raw):

* ``none``: the plain integral (the paper's RISE);
* ``conditional_integration``: I_{k+1} = I_k while the command is saturated and r_k pushes it further
  (u_raw != u_sat and r_k u_raw > 0), else the plain integral (control_toolbox's CONDITIONAL_INTEGRATION);
* ``back_calculation``: I_{k+1} = I_k + Te (r_k + (u_sat - u_raw) / Tt), Tt the tracking time constant
  (control_toolbox's BACK_CALCULATION);
* ``clamp``: the plain integral clipped to [i_min, i_max] (control_toolbox's integrator limits).
"""
from __future__ import annotations

from hdd_common.jit import jit

ANTI_WINDUP_STRATEGIES = ("none", "conditional_integration", "back_calculation", "clamp")
AW_NONE, AW_CONDITIONAL_INTEGRATION, AW_BACK_CALCULATION, AW_CLAMP = range(4)


@jit
def integral_next(integral: float, sample_time: float, rate: float, u_raw: float, u_sat: float, strategy: int,
                  tracking_time_constant: float, i_min: float, i_max: float) -> float:
    """I_{k+1} from I_k and the integrand r_k = ``rate`` under ``strategy`` (an index of ANTI_WINDUP_STRATEGIES)."""
    if strategy == AW_CONDITIONAL_INTEGRATION:
        if u_raw != u_sat and rate * u_raw > 0.0:
            return integral
        return integral + sample_time * rate
    if strategy == AW_BACK_CALCULATION:
        return integral + sample_time * (rate + (u_sat - u_raw) / tracking_time_constant)
    nxt = integral + sample_time * rate
    if strategy == AW_CLAMP:
        if nxt > i_max:
            return i_max
        if nxt < i_min:
            return i_min
    return nxt
