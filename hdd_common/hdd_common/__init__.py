"""Shared helpers of the HDD servo project.

Pure Python (no ROS imports; the math packages use only these): param_spec, params_file, saturation, sim_time, jit,
lti, histogram, topics, commander_guard, node_cli, display. rclpy glue for the nodes (these import or drive rclpy):
ros_runtime, ros_params, loop_transport, wire, recorder_match.

The names below are imported on first use (PEP 562), not with the package: ``sat`` pulls in numba (~0.3 s), which
a `ros2 param` call, importing hdd_common.node_cli, must not pay.
"""
from __future__ import annotations

import importlib
from typing import Any

_EXPORTS = {"ParamSpec": "param_spec", "validate": "param_spec", "sat": "saturation",
            "sample_time_ns": "sim_time", "stamp_at": "sim_time", "time_at": "sim_time"}

__all__ = list(_EXPORTS)


def __getattr__(name: str) -> Any:
    if name not in _EXPORTS:
        raise AttributeError(f"module 'hdd_common' has no attribute {name!r}")
    return getattr(importlib.import_module(f"hdd_common.{_EXPORTS[name]}"), name)
