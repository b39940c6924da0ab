"""Tools of the HDD servo loop, one subpackage per concern:

- ``engine``: the simulation engine (in-process and batch runs on the compiled kernels, run configurations);
- ``bag``: rosbag2-compatible MCAP bags (write, read, inspect, decode to numpy), without ROS;
- ``evaluation``: metrics, scoring from bags, the paper study, the tuner, reports and plots;
- ``rostools``: ROS tooling (recorder and player nodes, the ``ros2`` command fallback, graph runner, composed mode).
"""
