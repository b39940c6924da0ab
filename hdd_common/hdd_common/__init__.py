"""Shared pure-Python helpers of the HDD servo project (no ROS imports)."""

from hdd_common.param_spec import ParamSpec, validate
from hdd_common.saturation import sat
from hdd_common.sim_time import sample_time_ns, stamp_at, time_at

__all__ = ["ParamSpec", "validate", "sat", "sample_time_ns", "stamp_at", "time_at"]
