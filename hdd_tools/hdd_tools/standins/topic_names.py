"""ROS 2's rules on topic names that the command-line tools share (no imports: `ros2 topic list` starts fast)."""


def topic_is_hidden(name: str) -> bool:
    """rosbag2's (and rclpy's) rule: a token of the name starts with '_' (e.g. /hdd/_display/command)."""
    return any(token.startswith("_") for token in name.split("/") if token)


def is_service_event_topic(name: str) -> bool:
    return name.endswith("/_service_event")
