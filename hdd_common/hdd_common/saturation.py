"""Symmetric saturation shared by the controller output and the plant's actuator limit."""

from hdd_common.jit import jit


@jit
def sat(u: float, limit: float) -> float:
    """Clip ``u`` to ``[-limit, limit]`` (``limit`` >= 0); NaN passes through unchanged."""
    # Plain comparisons rather than min/max so a NaN command stays NaN (visible) instead of
    # silently becoming +-limit.
    if u > limit:
        return limit
    if u < -limit:
        return -limit
    return u
