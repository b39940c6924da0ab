"""Excitation signals for measuring frequency responses through the running loop, as a servo analyser injects
them: a multisine (periodic, every bin of its period excited, Schroeder phases for a low crest factor) or a
linear swept sine, added at the plant input (to the command) or at the error (to the measured error).

The signal is a pure function of the sample index, so the same sample gets the same value wherever it is
computed; it is zero outside [start, start + duration).
"""
from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass

import numpy as np

from hdd_common.param_spec import ParamSpec

KINDS = ("none", "multisine", "swept_sine")
POINTS = ("input", "error")

EXCITATION_PARAMETERS: tuple[ParamSpec, ...] = (
    ParamSpec("excitation.kind", "none", "frequency-response excitation added in the loop", choices=KINDS),
    ParamSpec("excitation.point", "input", "where it is added: input = to the command [A or V], error = to the "
              "measured error e = qd - y [m]", choices=POINTS),
    ParamSpec("excitation.amplitude", 0.0, "amplitude (multisine: rms; swept sine: peak), in the unit of the "
              "point", min=0.0),
    ParamSpec("excitation.f_min", 100.0, "lowest excited frequency", "Hz", min=0.0, min_exclusive=True),
    ParamSpec("excitation.f_max", 10000.0, "highest excited frequency", "Hz", min=0.0, min_exclusive=True),
    ParamSpec("excitation.period", 2048, "multisine: samples per period (bins k / (period Ts))", "", min=16),
    ParamSpec("excitation.start_time", 0.0, "when the excitation starts", "s", min=0.0),
    ParamSpec("excitation.duration", 1.0, "how long it lasts (swept sine: the sweep time)", "s", min=0.0,
              min_exclusive=True),
)


@dataclass(frozen=True)
class Excitation:
    kind: str
    point: str
    amplitude: float
    f_min: float
    f_max: float
    period: int
    start_time: float
    duration: float
    sample_time: float

    @classmethod
    def from_values(cls, values: Mapping[str, object]) -> Excitation:
        return cls(str(values["excitation.kind"]), str(values["excitation.point"]),
                   float(values["excitation.amplitude"]), float(values["excitation.f_min"]),  # type: ignore[arg-type]
                   float(values["excitation.f_max"]), int(values["excitation.period"]),  # type: ignore[arg-type,call-overload]
                   float(values["excitation.start_time"]), float(values["excitation.duration"]),  # type: ignore[arg-type]
                   float(values["sample_time"]))  # type: ignore[arg-type]

    @property
    def active(self) -> bool:
        return self.kind != "none" and self.amplitude > 0.0

    def bins(self) -> np.ndarray:
        """Multisine: the excited bins k (frequency k / (period Ts)) in [f_min, f_max], below Nyquist."""
        df = 1.0 / (self.period * self.sample_time)
        k = np.arange(1, self.period // 2)
        f = k * df
        return k[(f >= self.f_min) & (f <= self.f_max)]

    def signal(self, n: int) -> np.ndarray:
        """Samples 0 .. n-1."""
        out = np.zeros(n)
        if not self.active:
            return out
        t = np.arange(n) * self.sample_time
        on = (t >= self.start_time) & (t < self.start_time + self.duration)
        tau = t - self.start_time
        if self.kind == "multisine":
            k = self.bins()
            if k.size == 0:
                return out
            phases = -math.pi * np.arange(k.size) * (np.arange(k.size) + 1) / k.size  # Schroeder
            idx = np.arange(n) - int(round(self.start_time / self.sample_time))
            s = np.zeros(n)
            for kk, ph in zip(k, phases):
                s += np.cos(2.0 * math.pi * kk * idx / self.period + ph)
            s *= self.amplitude / math.sqrt(k.size / 2.0)  # rms = amplitude
        else:
            rate = (self.f_max - self.f_min) / self.duration
            s = self.amplitude * np.sin(2.0 * math.pi * (self.f_min * tau + 0.5 * rate * tau * tau))
        out[on] = s[on]
        return out


def excitation_reasons(values: Mapping[str, object]) -> list[str]:
    """Consistency: f_min < f_max below the Nyquist frequency; a multisine needs a bin in the band."""
    if values.get("excitation.kind", "none") == "none":
        return []
    te = float(values["sample_time"])  # type: ignore[arg-type]
    f_min, f_max = float(values["excitation.f_min"]), float(values["excitation.f_max"])  # type: ignore[arg-type]
    reasons = []
    if not f_min < f_max:
        reasons.append(f"excitation.f_min: {f_min:g} Hz must be < excitation.f_max {f_max:g} Hz")
    if f_max >= 0.5 / te:
        reasons.append(f"excitation.f_max: {f_max:g} Hz must be below the Nyquist frequency {0.5 / te:g} Hz")
    if not reasons and values["excitation.kind"] == "multisine" and Excitation.from_values(values).bins().size == 0:
        reasons.append("excitation.period: no multisine bin between excitation.f_min and excitation.f_max")
    return reasons
