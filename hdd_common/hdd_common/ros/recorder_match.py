"""Whether the recorder reads a publisher's topic yet (rclpy glue: a graph query).

A loop node must not send sample 0 before the recorder is matched, or the bag misses the first messages (reliable
messages sent before matching are lost). Counting subscribers is not enough: any other reader (a live view, a
second recorder, `ros2 topic echo`) would stand in for the recorder. So the recorder is told by its node name, as
rosbag2 names it, and every reader the graph lists must be matched.
"""
from __future__ import annotations

from typing import Any

RECORDER_NODE = "rosbag2_recorder"  # ours (hdd_tools.standins.recorder_node) and rosbag2's


def recorder_reads(node: Any, publisher: Any, topic: str) -> bool:
    """True when the recorder reads what ``publisher`` sends on ``topic``: in process (composed mode: the bus
    delivers to it directly), or over DDS, named among the topic's readers, with every listed reader matched."""
    if getattr(publisher, "local_subscription_count", lambda: 0)() > 0:
        return True
    readers = node.get_subscriptions_info_by_topic(topic)
    if not any(r.node_name == RECORDER_NODE for r in readers):
        return False
    return publisher.get_subscription_count() >= len(readers)
