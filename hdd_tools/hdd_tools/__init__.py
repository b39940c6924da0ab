"""Tools of the HDD servo loop, one subpackage per concern:
- ``engine``: the simulation engine (in-process and batch runs on the compiled kernels, run configurations);
- ``bag``: rosbag2-compatible MCAP bags (write, read, inspect, decode to numpy), without ROS;
- ``analysis``: metrics, PES, the scorer, margins, segments, Table 2 and plots (no ROS tooling);
- ``experiments``: the paper study, the tuner, sweeps, the seek and benchmark studies;
- ``rostools``: ROS tooling (graph runner, composed mode, live view, two hosts);
- ``standins``: stand-ins for ros2cli and rosbag2 where they are missing (``ros2`` command, recorder, player).
"""
