"""Velocity estimate from sampled positions (e1' is not measured on a drive).

v_k = a v_{k-1} + (1 - a) (y_k - y_{k-1}) / Te with a = exp(-2 pi fc Te), v_0 = 0: a first-order
low-pass of the backward difference, discretised by matching the pole (exact for a step).
"""

from __future__ import annotations

import math

from hdd_common.jit import jit


def filter_pole(sample_time: float, cutoff_hz: float) -> float:
    """a = exp(-2 pi fc Te); cutoff_hz <= 0 or inf disables the filter (a = 0)."""
    if not sample_time > 0.0:
        raise ValueError(f"sample_time must be > 0, got {sample_time!r}")
    if cutoff_hz <= 0.0 or math.isinf(cutoff_hz):
        return 0.0
    return math.exp(-2.0 * math.pi * cutoff_hz * sample_time)


@jit
def filtered_difference(pole: float, sample_time: float, previous: float, y: float, value: float) -> float:
    """v_k from v_{k-1} = value, y_{k-1} = previous and y_k: the one implementation (kernels, FilteredDifference)."""
    return pole * value + (1.0 - pole) * ((y - previous) / sample_time)


class FilteredDifference:
    """Filtered backward difference of a scalar signal (a convenience around filtered_difference)."""

    def __init__(self, sample_time: float, cutoff_hz: float) -> None:
        self.sample_time = sample_time
        self.cutoff_hz = cutoff_hz
        self.pole = filter_pole(sample_time, cutoff_hz)
        self.reset()

    def reset(self) -> None:
        """Forget the history: the next sample is treated as the first (output 0)."""
        self._previous: float | None = None
        self._value = 0.0

    @property
    def value(self) -> float:
        """Latest estimate."""
        return self._value

    def update(self, y: float) -> float:
        """Feed y_k, return the filtered derivative estimate v_k."""
        previous, self._previous = self._previous, y
        if previous is not None:
            self._value = filtered_difference(self.pole, self.sample_time, previous, y, self._value)
        return self._value
