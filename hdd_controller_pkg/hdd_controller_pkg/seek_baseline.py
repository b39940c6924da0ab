"""The HDD benchmark's baseline (PID + notches, benchmark_baseline.py) as a seek's follower, in process.

Its law is the engine's (kernels.baseline_update, stepped with the matrices of
benchmark_baseline.error_to_command): one command per plant input and sample (u_0, u_1 for the benchmark's
Tu = Ts/2), so it has no VcmCommand and the controller node refuses it; the seek study drives it with the plant's
advance_commands. It offers the part of SampledController's interface a SeekServo uses (update, state,
last_output, continue_from_state) plus ``commands``. Bumpless switch: on the first sample after
continue_from_state its state is benchmark_baseline.bumpless_state, whose two commands equal the last command of
the law before (the seek's). Besides the law it keeps the kernel's filtered velocity estimate (derivative.py), which
the servo reports and a following seek continues.
"""
from __future__ import annotations

import math
from collections.abc import Mapping

import numpy as np

from hdd_controller_pkg import kernels as K
from hdd_controller_pkg.benchmark_baseline import bumpless_state
from hdd_controller_pkg.controllers import BaselineArrays, ControlOutput, make_controller
from hdd_controller_pkg.derivative import filtered_difference
from hdd_controller_pkg.reference import Reference

BASELINE = "benchmark_baseline"


class BaselineFollower:
    """One run of the benchmark baseline; its error unit is ``seek.track_pitch`` (the benchmark's track)."""

    controller_type = BASELINE

    def __init__(self, values: Mapping[str, object]) -> None:
        packed = make_controller({**values, "controller_type": BASELINE})  # validated values, the kernel's vectors
        self.values = packed.values
        self.sample_time = packed.sample_time
        self.parameters = packed.parameters
        f = lambda name: float(self.values[name])  # noqa: E731
        self._reference = Reference(str(self.values["reference.type"]), f("reference.target"), f("reference.step_time"),
                                    f("reference.amplitude"), f("reference.frequency"))
        self.position_unit = f("seek.track_pitch")
        self._cs = K.initial_state(packed.nn_size)
        self._b = BaselineArrays(self.sample_time)  # the node's own matrices, state and scratch of this law
        self._out = np.zeros(len(K.OUTPUT_FIELDS))
        self._last_k: int | None = None
        self._last: ControlOutput | None = None
        self._bumpless_target: float | None = None

    @property
    def state(self) -> np.ndarray:
        """The kernel-layout state (sample count, last command, velocity estimate), a copy; the PID + notch state
        is ``baseline_state``."""
        return self._cs.copy()

    @property
    def baseline_state(self) -> np.ndarray:
        return self._b.x.copy()

    @property
    def last_output(self) -> ControlOutput | None:
        return self._last

    @property
    def commands(self) -> tuple[float, ...]:
        """The latest sample's commands, one per plant input [A]."""
        return tuple(self._b.u.tolist())

    def continue_from_state(self, state: np.ndarray, last: ControlOutput | None) -> None:
        """Take over another law's run (kernel layout, e.g. the seek's) from its next sample, bumpless."""
        K.continue_state(self._cs, state, False, False)  # sample count, last command, velocity estimate
        last_k = int(self._cs[K.X_LAST_K])
        self._last_k = None if last_k < 0 else last_k
        self._last = last
        self._bumpless_target = float(self._cs[K.X_LAST_U]) if last_k >= 0 else None

    def update(self, k: int, y: float) -> ControlOutput:
        """Commands for y_k of sample k (in order, as SampledController.update)."""
        if self._last_k is not None and k != self._last_k + 1:
            if k == self._last_k:
                return self._last  # type: ignore[return-value]
            raise ValueError(f"update({k}) out of order: expected sample {self._last_k + 1}")
        if not math.isfinite(y):
            raise ValueError(f"update({k}): measurement must be finite, got {y!r}")
        cs, cp = self._cs, self.parameters
        previous = cs[K.X_PREVIOUS] if cs[K.X_HAS_PREVIOUS] != 0.0 else y
        if cs[K.X_HAS_PREVIOUS] != 0.0:
            cs[K.X_VELOCITY] = filtered_difference(cp[K.C_POLE], self.sample_time, previous, y, cs[K.X_VELOCITY])
        cs[K.X_PREVIOUS], cs[K.X_HAS_PREVIOUS] = y, 1.0
        if self._bumpless_target is not None:
            qd = self._reference.at(k * self.sample_time)[0]
            self._b.x[:] = bumpless_state(self.sample_time, (qd - y) / self.position_unit,
                                        (qd - previous) / self.position_unit, self._bumpless_target)
            self._bumpless_target = None
        b = self._b
        K.baseline_update(cp, cs, float(k), y, self._out, *b.matrices, b.x, b.x_next, b.error, b.u,
                          self.position_unit)
        self._last_k = k
        row = self._out.tolist()
        out = self._last = ControlOutput(BASELINE, *row[:K.O_W_NORM + 1], (), row[K.O_U_RAW], row[K.O_U], False)
        return out
