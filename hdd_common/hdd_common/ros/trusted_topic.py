"""The trusted publisher of a loop node's input topic, looked at through the node's graph (rclpy glue).

Plant (/hdd/command) and controller (/hdd/measurement) look at their input the same way: list the topic's
publishers (``get_publishers_info_by_topic``), count the writers their reader matched, and let
hdd_common.loop_supervision.TrustBinding judge. Composed, the input comes over the in-process bus, which no outside
publisher reaches: the graph is listed (a rogue is reported) but no matched count is given.
"""
from __future__ import annotations

from typing import Any

from hdd_common.commander_guard import NAMING_TIMEOUT, Verdict, publishers_of
from hdd_common.loop_supervision import TrustBinding
from hdd_common.ros.loop_transport import matched_writer_count


class TrustedTopic:
    """``node``: an rclpy node; ``subscription``: its loop subscription of ``topic`` (hdd_common.ros.loop_transport)."""

    def __init__(self, node: Any, topic: str, subscription: Any, bus_fed: bool) -> None:
        self.node, self.topic, self.subscription, self.bus_fed = node, topic, subscription, bus_fed
        self.matched_now = matched_writer_count(subscription)  # read per message, on the loop's path
        self.binding = TrustBinding()

    def judge(self, matched: int | None = None) -> Verdict:
        """List the graph and judge it; ``matched``: the reader's writer count if just read (else read here)."""
        listed = publishers_of(self.node.get_publishers_info_by_topic(self.topic))
        if self.bus_fed:
            return self.binding.check(listed, None)
        return self.binding.check(listed, self.subscription.get_publisher_count() if matched is None else matched)

    def look(self, matched: int | None = None, naming_timeout: float = NAMING_TIMEOUT) -> Verdict:
        """Judge, and for a new fault look again until its publishers are named (TrustBinding.settle)."""
        return self.binding.settle(self.judge(matched), self.judge, naming_timeout)

    def release(self) -> None:
        """The trusted publisher left: the next one seen alone is trusted (TrustBinding.release)."""
        self.binding.release()
