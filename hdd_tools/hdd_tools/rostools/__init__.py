"""ROS tooling: the graph runner, composed mode, the live view and two hosts."""
