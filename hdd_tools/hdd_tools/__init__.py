"""Offline tools of the HDD servo project (in-process simulation; no ROS)."""
