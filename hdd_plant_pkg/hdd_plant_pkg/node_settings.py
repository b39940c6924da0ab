"""The plant node's run-time settings (ROS-free): which node parameter sets which of the node's attributes.

A parameter set while the loop runs is applied between advancing sample k and measuring k+1 (plant_node's
_apply_pending): ``split_changes`` tells the node's own settings, the live view's display_rate and the plant's
physics apart.
"""
from __future__ import annotations

from collections.abc import Callable, Mapping
from typing import Any

RUN_TIME_SETTINGS: tuple[tuple[str, str, Callable[[Any], object]], ...] = (
    ("command_timeout", "command_timeout", float),
    ("startup_timeout", "startup_timeout", float),
    ("fault.commander_action", "commander_action", str),
    ("fault.accept_restarted_commander", "accept_restarted", bool),
    ("fault.safe_action", "safe_action", str),
    ("fault.step_period", "fault_step_period", float),
    ("fault.recovery_timeout", "recovery_timeout", float),
    ("fault.command_limit", "command_limit", float),
)
"""(node parameter, the node's attribute it sets, its type) of the node settings a run-time change may set."""
DISPLAY_RATE = "display_rate"


def split_changes(changes: Mapping[str, object]) -> tuple[dict[str, object], float | None, dict[str, object]]:
    """(attribute -> value of the node settings in ``changes``, the new display_rate or None, the rest: the plant's
    physics)."""
    physics = dict(changes)
    settings = {attr: kind(physics.pop(name)) for name, attr, kind in RUN_TIME_SETTINGS if name in physics}
    display_rate = float(physics.pop(DISPLAY_RATE)) if DISPLAY_RATE in physics else None  # type: ignore[arg-type]
    return settings, display_rate, physics
