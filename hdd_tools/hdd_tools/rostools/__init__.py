"""ROS tooling: recorder and player nodes, the ros2 command fallback, the graph runner and composed mode."""
