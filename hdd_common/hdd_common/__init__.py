"""Shared helpers of the HDD servo project.

Pure Python (no ROS imports; the math packages use only these): param_spec, params_file, saturation, sim_time, jit,
lti, histogram, topics, commander_guard, node_cli. rclpy glue for the nodes (these import or drive rclpy):
ros_runtime, ros_params, loop_transport, wire, recorder_match.
"""

from hdd_common.param_spec import ParamSpec, validate
from hdd_common.saturation import sat
from hdd_common.sim_time import sample_time_ns, stamp_at, time_at

__all__ = ["ParamSpec", "validate", "sat", "sample_time_ns", "stamp_at", "time_at"]
