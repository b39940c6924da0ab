"""Sampled HDD track-following controllers: RISE + NN feedforward, PD and PID, with anti-windup (no ROS)."""

from hdd_controller_pkg.controllers import ControlOutput, SampledController, make_controller

__all__ = ["ControlOutput", "SampledController", "make_controller"]
