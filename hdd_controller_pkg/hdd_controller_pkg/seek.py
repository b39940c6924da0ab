"""Seek law: a proximate time-optimal servo (PTOS, Workman 1987) as compiled scalar functions.

With e = target - y, v the velocity estimate, b the plant's acceleration per volt and alpha in (0, 1] the
acceleration discount factor, the command is u = sat(k2 (f(e) - v), u_max) with the velocity demand

    f(e) = (k1 / k2) e                                          for |e| <= y_l (the switching distance)
    f(e) = sign(e) (sqrt(2 alpha b u_max |e|) - u_max / k2)     for |e| >  y_l,

clipped to the velocity limit. k1 = u_max / y_l and k2 = sqrt(2 k1 / (alpha b)) make f and its slope continuous
at |e| = y_l; inside, u = k1 e - k2 v is a PD law with damping ratio 1 / sqrt(2 alpha). Far from the target the
head decelerates on a square-root profile with alpha times the deceleration of a saturated command: the margin
absorbs friction and gain errors (alpha = 1 is bang-bang, time-optimal and fragile).

The seek shares the controller kernel's state layout (kernels.X_*) for the sample count, the last command and the
velocity estimate, so the follower that takes over (kernels.continue_state) starts bumpless from the seek's last
command and continues its velocity estimate.
"""
from __future__ import annotations

import math

from hdd_common.jit import jit
from hdd_common.saturation import sat
from hdd_controller_pkg import kernels as K
from hdd_controller_pkg.derivative import filtered_difference

MODES = ("seek", "settle", "follow")  # index = the mode code seek_update returns
MODE_SEEK, MODE_SETTLE, MODE_FOLLOW = range(3)

# Seek parameter vector: target, u_max, k1, k2, y_l, 2 alpha b u_max, velocity limit, settle window, Te, pole.
(S_TARGET, S_U_MAX, S_K1, S_K2, S_SWITCH, S_DECEL2, S_V_LIMIT, S_WINDOW, S_TE, S_POLE) = range(10)
SEEK_PARAMETER_SIZE = 10


@jit
def ptos_gains(u_max: float, acceleration_gain: float, switching_distance: float,
               discount: float) -> tuple[float, float]:
    """(k1, k2) of the linear zone that make the velocity profile continuous with a continuous slope."""
    k1 = u_max / switching_distance
    return k1, math.sqrt(2.0 * k1 / (discount * acceleration_gain))


@jit
def ptos_velocity(e: float, k1: float, k2: float, switching_distance: float, u_max: float, decel2: float,
                  velocity_limit: float) -> float:
    """The velocity demand f(e) (decel2 = 2 alpha b u_max), clipped to +-velocity_limit."""
    if abs(e) <= switching_distance:
        f = (k1 / k2) * e
    else:
        f = math.copysign(math.sqrt(decel2 * abs(e)) - u_max / k2, e)
    return sat(f, velocity_limit)


@jit
def seek_update(sp, cs, k: float, y: float, out) -> int:
    """One PTOS sample: fill ``out`` (layout kernels.O_*) and advance ``cs`` (layout kernels.X_*); return the mode.

    Returns MODE_FOLLOW, touching nothing, once |e| is inside the settle window: the follower computes this
    sample (from the seek's state, see kernels.continue_state)."""
    e = sp[S_TARGET] - y
    if abs(e) <= sp[S_WINDOW]:
        return MODE_FOLLOW
    v = cs[K.X_VELOCITY]
    if cs[K.X_HAS_PREVIOUS] != 0.0:
        v = filtered_difference(sp[S_POLE], sp[S_TE], cs[K.X_PREVIOUS], y, v)
        cs[K.X_VELOCITY] = v
    cs[K.X_PREVIOUS] = y
    cs[K.X_HAS_PREVIOUS] = 1.0
    cs[K.X_LAST_K] = k
    u_max = sp[S_U_MAX]
    k2 = sp[S_K2]
    f = ptos_velocity(e, sp[S_K1], k2, sp[S_SWITCH], u_max, sp[S_DECEL2], sp[S_V_LIMIT])
    u_raw = k2 * (f - v)
    for i in range(len(K.OUTPUT_FIELDS)):
        out[i] = 0.0
    out[K.O_QD] = sp[S_TARGET]
    out[K.O_QD_DOT] = f  # the demanded velocity: what the seek tracks
    out[K.O_Y] = y
    out[K.O_E1] = e
    out[K.O_E1_DOT] = f - v
    out[K.O_MU] = u_raw
    out[K.O_U_RAW] = u_raw
    out[K.O_U] = cs[K.X_LAST_U] = sat(u_raw, u_max)
    out[K.O_SATURATED] = 1.0 if abs(u_raw) > u_max else 0.0
    return MODE_SEEK if abs(e) > sp[S_SWITCH] else MODE_SETTLE
