"""rclpy glue of the nodes: the process runtime, ROS parameters, the loop's transport and wire format.

hdd_common itself is pure Python (no rclpy): the math packages use only that."""
