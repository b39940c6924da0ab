"""Sampled HDD track-following controllers: RISE + NN feedforward and PD (no ROS)."""

from hdd_controller_pkg.controllers import (
    ControlOutput,
    Controller,
    PdController,
    RiseNnController,
    make_controller,
)

__all__ = ["ControlOutput", "Controller", "PdController", "RiseNnController", "make_controller"]
