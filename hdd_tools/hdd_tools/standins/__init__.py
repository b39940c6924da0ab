"""Stand-ins for ROS 2 tools where they are missing: the `ros2` command (ros2cli_lite) where ros2cli is absent,
and the MCAP recorder and player nodes of `ros2 bag record` / `ros2 bag play`."""
