"""Declarative parameter specifications with one-line validation reasons.

A :class:`ParamSpec` describes one flat ROS-style parameter (dotted name). ``check`` returns
``None`` for an acceptable value or a one-line reason that names the parameter and what is
allowed, so nodes can refuse a ``set_parameters`` request with a readable message.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Iterable, Mapping, Sequence
from dataclasses import dataclass

ParamValue = float | int | str | bool
ConsistencyCheck = Callable[[Mapping[str, object]], list[str]]


def _type_name(value: object) -> str:
    return type(value).__name__


@dataclass(frozen=True)
class ParamSpec:
    """One parameter: its type is the type of ``default`` (float, int, str or bool)."""

    name: str
    default: ParamValue
    description: str
    unit: str = ""
    min: float | None = None
    max: float | None = None
    choices: tuple[str, ...] | None = None
    read_only: bool = False
    # Extension: some bounds must be strict (sample time, Coulomb force); kept off by default.
    min_exclusive: bool = False

    def range_text(self) -> str:
        """Human-readable allowed values, e.g. ``>= 0`` or ``one of step, sine``."""
        if self.choices is not None:
            return "one of " + ", ".join(self.choices)
        parts = []
        if self.min is not None:
            parts.append(f"{'>' if self.min_exclusive else '>='} {self.min:g}")
        if self.max is not None:
            parts.append(f"<= {self.max:g}")
        return " and ".join(parts) if parts else "any finite value"

    def check(self, value: object) -> str | None:
        """Return None if ``value`` is acceptable, else a one-line reason naming the parameter."""
        expected = type(self.default)
        unit = f" [{self.unit}]" if self.unit else ""
        # bool is a subclass of int in Python: test it first so True is never a gain.
        if expected is bool:
            if not isinstance(value, bool):
                return f"{self.name}: expected a bool, got {_type_name(value)} {value!r}"
            return None
        if expected is str:
            if not isinstance(value, str):
                return f"{self.name}: expected a string, got {_type_name(value)} {value!r}"
            if self.choices is not None and value not in self.choices:
                return f"{self.name}: {value!r} is not allowed, must be {self.range_text()}"
            return None
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            kind = "an integer" if expected is int else "a number"
            return f"{self.name}: expected {kind}, got {_type_name(value)} {value!r}"
        if expected is int and not isinstance(value, int):
            return f"{self.name}: expected an integer, got {_type_name(value)} {value!r}"
        if not math.isfinite(value):
            return f"{self.name}: {value!r} is not finite, must be {self.range_text()}{unit}"
        too_low = self.min is not None and (
            value <= self.min if self.min_exclusive else value < self.min
        )
        too_high = self.max is not None and value > self.max
        if too_low or too_high:
            return f"{self.name}: {value!r} is out of range, must be {self.range_text()}{unit}"
        return None


def spec_map(specs: Iterable[ParamSpec]) -> dict[str, ParamSpec]:
    """Index specs by name."""
    return {s.name: s for s in specs}


def defaults_of(specs: Iterable[ParamSpec]) -> dict[str, ParamValue]:
    """Flat dict name -> default value."""
    return {s.name: s.default for s in specs}


def validate(
    specs: Sequence[ParamSpec],
    values: Mapping[str, object],
    checks: Sequence[ConsistencyCheck] = (),
) -> list[str]:
    """All reasons why ``values`` is not acceptable (empty list = valid).

    Unknown names are reported; missing names are fine (defaults apply). Cross-parameter
    ``checks`` run on the merged (defaults + values) dict, only once every single value is valid,
    so they can assume well-typed inputs.
    """
    by_name = spec_map(specs)
    reasons = [f"{name}: unknown parameter" for name in values if name not in by_name]
    for name, value in values.items():
        if name in by_name:
            reason = by_name[name].check(value)
            if reason is not None:
                reasons.append(reason)
    if not reasons:
        merged = {**defaults_of(specs), **values}
        for consistency in checks:
            reasons.extend(consistency(merged))
    return reasons


def merged_or_raise(
    specs: Sequence[ParamSpec],
    values: Mapping[str, object],
    checks: Sequence[ConsistencyCheck] = (),
) -> dict[str, object]:
    """Defaults overlaid with ``values``; raise ValueError listing every reason if invalid."""
    reasons = validate(specs, values, checks)
    if reasons:
        raise ValueError("invalid parameters: " + "; ".join(reasons))
    return {**defaults_of(specs), **values}
