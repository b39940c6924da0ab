"""ROS adapter of ParamSpec: declare parameters with descriptors and read them back (imports rclpy).

The pure modules never import this file; only nodes do.
"""
from __future__ import annotations

import math
from collections.abc import Callable, Iterable, Mapping

from rcl_interfaces.msg import (FloatingPointRange, IntegerRange, ParameterDescriptor, ParameterType,
                                SetParametersResult)
from rclpy.exceptions import InvalidParameterTypeException, InvalidParameterValueException
from rclpy.node import Node

from hdd_common.param_spec import ParamSpec
from hdd_common.params_file import integer_for_double_reason
from hdd_common.ros.ros_runtime import StartupError

_TYPES = {
    bool: ParameterType.PARAMETER_BOOL,
    int: ParameterType.PARAMETER_INTEGER,
    float: ParameterType.PARAMETER_DOUBLE,
    str: ParameterType.PARAMETER_STRING,
}


class ParameterStartupError(StartupError):
    """A parameter given at start-up (command line or params file) is refused."""


def descriptor(spec: ParamSpec) -> ParameterDescriptor:
    """ParameterDescriptor with type, description (with unit), range and read-only flag."""
    kind = type(spec.default)
    unit = f" [{spec.unit}]" if spec.unit else ""
    desc = ParameterDescriptor(
        name=spec.name,
        type=_TYPES[kind],
        description=f"{spec.description}{unit}",
        read_only=spec.read_only,
    )
    if spec.choices is not None:
        desc.additional_constraints = "one of: " + ", ".join(spec.choices)
    elif kind in (int, float) and (spec.min is not None or spec.max is not None):
        lo = -math.inf if spec.min is None else spec.min
        hi = math.inf if spec.max is None else spec.max
        if kind is float:
            desc.floating_point_range = [FloatingPointRange(from_value=float(lo), to_value=float(hi), step=0.0)]
        else:  # integer ranges cannot be infinite: clamp to int64
            big = 2**63 - 1
            desc.integer_range = [IntegerRange(from_value=max(int(lo) if math.isfinite(lo) else -big, -big),
                                               to_value=min(int(hi) if math.isfinite(hi) else big, big), step=1)]
        if spec.min_exclusive:
            desc.additional_constraints = f"> {spec.min:g}"
    return desc


def declare(node: Node, specs: Iterable[ParamSpec], defaults: dict[str, object] | None = None) -> dict[str, object]:
    """Declare every spec on the node; return the flat dict of values in effect (overrides applied).

    Raises ParameterStartupError with one line naming the parameter when an override has the wrong type or is
    out of the descriptor's range (rclpy raises for both at declaration).
    """
    defaults = defaults or {}
    values: dict[str, object] = {}
    for spec in specs:
        default = defaults.get(spec.name, spec.default)
        try:
            param = node.declare_parameter(spec.name, default, descriptor(spec))
        except InvalidParameterTypeException as exc:
            given = _override_value(node, spec.name)
            if isinstance(spec.default, float) and isinstance(given, int) and not isinstance(given, bool):
                raise ParameterStartupError(integer_for_double_reason(spec.name, given)) from None
            raise ParameterStartupError(f"{spec.name}: wrong type, expected {type(spec.default).__name__} "
                                        f"({exc})") from None
        except InvalidParameterValueException as exc:
            raise ParameterStartupError(f"{spec.name}: {exc}, must be {spec.range_text()}") from None
        values[spec.name] = param.value
    return values


def declare_checked(
    node: Node,
    physics_specs: Iterable[ParamSpec],
    plumbing_specs: Iterable[ParamSpec],
    validate_values: Callable[[Mapping[str, object]], list[str]],
    defaults: dict[str, object] | None = None,
) -> tuple[dict[str, object], dict[str, object]]:
    """Declare a node's physics and plumbing parameters; StartupError naming any unknown or invalid one."""
    plumbing_specs = tuple(plumbing_specs)
    physics = declare(node, physics_specs, defaults)
    plumbing = declare(node, plumbing_specs)
    unknown = undeclared_overrides(node)
    if unknown:
        raise StartupError(f"unknown parameter(s) {', '.join(unknown)}; "
                           f"see `ros2 param list {node.get_fully_qualified_name()}`")
    check_values(physics, plumbing, plumbing_specs, validate_values)
    return physics, plumbing


def check_values(physics: Mapping[str, object], plumbing: Mapping[str, object], plumbing_specs: Iterable[ParamSpec],
                 validate_values: Callable[[Mapping[str, object]], list[str]]) -> None:
    """StartupError naming every invalid value (the physics as a whole, each plumbing value on its own)."""
    reasons = validate_values(physics)
    reasons += [r for spec in plumbing_specs if (r := spec.check(plumbing[spec.name])) is not None]
    if reasons:
        raise StartupError("; ".join(reasons))


def read_checked(
    node: Node,
    physics_specs: Iterable[ParamSpec],
    plumbing_specs: Iterable[ParamSpec],
    validate_values: Callable[[Mapping[str, object]], list[str]],
) -> tuple[dict[str, object], dict[str, object]]:
    """The declared parameters' values in effect now (those set since the last read included), validated:
    what a configure or an activate starts from. StartupError naming any invalid one."""
    plumbing_specs = tuple(plumbing_specs)
    physics = {spec.name: node.get_parameter(spec.name).value for spec in physics_specs}
    plumbing = {spec.name: node.get_parameter(spec.name).value for spec in plumbing_specs}
    check_values(physics, plumbing, plumbing_specs, validate_values)
    return physics, plumbing


def _override_value(node: Node, name: str) -> object:
    override = node._parameter_overrides.get(name)  # rclpy has no public view of its overrides
    return None if override is None else override.value


def undeclared_overrides(node: Node) -> list[str]:
    """Names given on the command line or in a params file that the node does not know."""
    return sorted(name for name in node._parameter_overrides if not node.has_parameter(name))


def change_validator(
    node: Node,
    specs: Iterable[ParamSpec],
    validate_values: Callable[[Mapping[str, object]], list[str]],
    physics: Iterable[str],
    current: Mapping[str, object],
    pending: dict[str, object],
) -> None:
    """Install an on-set-parameters callback that refuses a bad change with its reason and queues a good one.

    `current` holds the values in effect, `pending` collects accepted changes until the node applies them at its
    next sample. Consistency (e.g. lugre.fs >= lugre.fc) is checked on current + pending + the new change, so a
    refused change leaves the loop exactly as it was.
    """
    by_name = {spec.name: spec for spec in specs}
    physics_names = tuple(physics)

    def on_set(params: list) -> SetParametersResult:
        changes: dict[str, object] = {}
        for param in params:
            spec = by_name.get(param.name)
            if spec is None:
                continue  # rclpy's own parameters (use_sim_time, ...)
            reason = spec.check(param.value)
            if reason is not None:
                return SetParametersResult(successful=False, reason=reason)
            changes[param.name] = param.value
        merged = {**current, **pending, **changes}
        reasons = validate_values({name: merged[name] for name in physics_names if name in merged})
        if reasons:
            return SetParametersResult(successful=False, reason="; ".join(reasons))
        pending.update(changes)
        return SetParametersResult(successful=True)

    node.add_on_set_parameters_callback(on_set)
