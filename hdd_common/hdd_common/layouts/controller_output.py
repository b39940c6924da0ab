"""The controller's output row: what the law computed for sample k, one float64 per field.

The controller kernels write it (hdd_controller_pkg.kernels), the engine records it per sample, ``ControlOutput``
is its record (with the law's name, the NN weights and the per-input commands, which are not in the row),
ControllerState.msg carries the record without the command part, and ``Command`` is what VcmCommand.msg carries.
"""
from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import NamedTuple

from hdd_common.layouts import fields_are

OUTPUT_FIELDS = ("qd", "qd_dot", "qd_ddot", "y", "e1", "e1_dot", "e2", "mu", "nn_output", "weight_norm", "u_raw",
                 "u", "saturated")
"""The row's fields in order: the reference (qd, qd', qd''), the measurement used, the errors e1, e1', e2, the
feedback term mu, the NN output and weight norm, the command before and after saturation, saturated (1.0 / 0.0)."""
(O_QD, O_QD_DOT, O_QD_DDOT, O_Y, O_E1, O_E1_DOT, O_E2, O_MU, O_NN, O_W_NORM, O_U_RAW, O_U,
 O_SATURATED) = range(len(OUTPUT_FIELDS))
OUTPUT_SIZE = len(OUTPUT_FIELDS)

CONTROLLER_STATE_FIELDS = ("controller_type", *OUTPUT_FIELDS[:O_W_NORM + 1], "weights", *OUTPUT_FIELDS[O_U_RAW:O_U + 1])
"""ControllerState.msg's fields after its stamp and sample index, in wire order: the law's name, the row up to the
weight norm, the weights, u_raw and u."""


@fields_are((*CONTROLLER_STATE_FIELDS, "saturated", "u_inputs"))
@dataclass(slots=True)
class ControlOutput:
    """Controller state after computing u_k (ControllerState.msg's fields, then VcmCommand.msg's saturated and
    u_inputs)."""

    controller_type: str
    qd: float
    qd_dot: float
    qd_ddot: float
    y: float
    e1: float
    e1_dot: float
    e2: float
    mu: float
    nn_output: float
    weight_norm: float
    weights: tuple[float, ...]
    u_raw: float
    u: float
    saturated: bool
    u_inputs: tuple[float, ...] = ()
    """One command per plant input within the sample (benchmark_baseline: the two half-sample commands, u = the
    first); empty: u held over the whole sample (every single-rate law)."""

    @classmethod
    def of_row(cls, controller_type: str, row: Sequence[float], weights: tuple[float, ...] = (),
               u_inputs: tuple[float, ...] = ()) -> ControlOutput:
        """The record of an output row (OUTPUT_FIELDS order) of the law ``controller_type``."""
        qd, qd_dot, qd_ddot, y, e1, e1_dot, e2, mu, nn_output, weight_norm, u_raw, u, saturated = row
        return cls(controller_type, qd, qd_dot, qd_ddot, y, e1, e1_dot, e2, mu, nn_output, weight_norm, weights, u_raw,
                   u, saturated != 0.0, u_inputs)


class Command(NamedTuple):
    """The command of one sample, as VcmCommand.msg carries it: what a controller's ``update`` returns."""

    u: float
    u_raw: float
    saturated: bool
    u_inputs: tuple[float, ...] = ()

    @classmethod
    def of_row(cls, row: Sequence[float], u_inputs: tuple[float, ...] = ()) -> Command:
        """The command part of an output row (OUTPUT_FIELDS order)."""
        # tuple.__new__: the tuple without NamedTuple's Python-level __new__ (a controller calls this per sample).
        return tuple.__new__(cls, (row[O_U], row[O_U_RAW], row[O_SATURATED] != 0.0, u_inputs))
