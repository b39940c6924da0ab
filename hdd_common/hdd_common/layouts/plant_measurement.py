"""The plant's measurement row: y_k and the true state at t_k, one float64 per field.

Both plant models write it (hdd_plant_pkg.kernels, hdd_plant_pkg.benchmark.kernels: the benchmark plant fills the
same row, with z = friction = 0), the engine records it per sample, ``PlantSample`` is its record and PlantState.msg
carries its true-state part.
"""
from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

from hdd_common.layouts import fields_are

MEASUREMENT_FIELDS = ("t", "y", "q", "q_dot", "z", "friction", "w_in", "w_out", "noise", "u_applied")
"""The row's fields in order: t_k, the measured y_k, q, q', the LuGre deflection z and force, the input and output
disturbances, the measurement noise, the command applied over the last sample after the actuator limit."""
(M_T, M_Y, M_Q, M_V, M_Z, M_FRICTION, M_W_IN, M_W_OUT, M_NOISE, M_U_APPLIED) = range(len(MEASUREMENT_FIELDS))
MEASUREMENT_SIZE = len(MEASUREMENT_FIELDS)

PLANT_STATE_FIELDS = MEASUREMENT_FIELDS[M_Q:]
"""PlantState.msg's fields after its stamp and sample index, in wire order: the row from q on (t is the stamp, y
goes out in Measurement.msg)."""


@fields_are(("sample", *MEASUREMENT_FIELDS))
@dataclass(slots=True)
class PlantSample:
    """True state and measurement at t_k: the sample index and the measurement row's fields."""

    sample: int
    t: float
    y: float
    q: float
    q_dot: float
    z: float
    friction: float
    w_in: float
    w_out: float
    noise: float
    u_applied: float

    @classmethod
    def of_row(cls, sample: int, row: Sequence[float]) -> PlantSample:
        """The record of sample ``sample``'s measurement row (MEASUREMENT_FIELDS order)."""
        return cls(sample, *row)
