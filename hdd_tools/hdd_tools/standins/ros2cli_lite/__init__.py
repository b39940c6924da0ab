"""A small `ros2` command for machines without ros2cli (no wheel exists for it).

It provides only the verbs this project needs (`run`, `bag`, `param`, `topic`, `node`, `daemon`), following
ros2cli's arguments, output and error messages, and steps aside for the real ros2cli wherever that is installed.
"""
