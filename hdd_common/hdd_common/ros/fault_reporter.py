"""The FaultEvent writer of a loop node (imports rclpy): one event per fault on /hdd/fault, logged too, and the drain
of a node's writers before it exits. Settings from hdd_common.loop_supervision; meaning in docs/faults.md."""
from __future__ import annotations

import time
from collections.abc import Iterable
from typing import Any

from hdd_interfaces.msg import FaultEvent
from rclpy.duration import Duration
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy

from hdd_common.loop_supervision import DRAIN_TIMEOUT, FAULT_DEPTH, FAULT_TOPIC

FAULT_QOS = QoSProfile(depth=FAULT_DEPTH, reliability=ReliabilityPolicy.RELIABLE,
                       durability=DurabilityPolicy.TRANSIENT_LOCAL)


class FaultReporter:
    """Publishes a node's fault events (``node`` names the sender in each event) and logs them."""

    def __init__(self, node: Node, sender: str) -> None:
        self.node, self.sender = node, sender
        self.publisher = node.create_publisher(FaultEvent, FAULT_TOPIC, FAULT_QOS)
        self.published = 0  # events in this writer's (transient local) history

    def renew(self, timeout: float = 1.0) -> None:
        """A new run: a writer with an empty history, so that a recorder of the next run does not get this run's
        events (transient local hands a late reader the whole history). The readers there get what was sent
        first (bounded: a dead reader never acknowledges)."""
        if not self.published:
            return
        drain([self.publisher], timeout)
        self.node.destroy_publisher(self.publisher)
        self.publisher = self.node.create_publisher(FaultEvent, FAULT_TOPIC, FAULT_QOS)
        self.published = 0

    def report(self, sample: int, stamp: tuple[int, int] | None, kind: str, action: str, detail: str,
               ignored: int, refused: int, publishers: list[str] | None = None) -> None:
        ev = FaultEvent()
        if stamp is not None:
            ev.stamp.sec, ev.stamp.nanosec = stamp
        ev.sample, ev.node, ev.kind, ev.action, ev.detail = sample, self.sender, kind, action, detail
        ev.ignored, ev.refused = ignored, refused
        ev.publishers = publishers or []
        self.publisher.publish(ev)
        self.published += 1
        text = f"fault {kind} at sample {sample}: {detail} -> {action}"
        if action == "resume":  # rclpy refuses one call site logging at two severities
            self.node.get_logger().info(text)
        else:
            self.node.get_logger().warning(text)

    def get_subscription_count(self) -> int:
        return self.publisher.get_subscription_count()

    def wait_for_all_acked(self, timeout: Any) -> bool:
        return self.publisher.wait_for_all_acked(timeout)


def drain(writers: Iterable[Any], timeout: float = DRAIN_TIMEOUT,
          bounds: dict[int, float] | None = None) -> None:
    """Let every reader acknowledge what each writer published, in order, within ``timeout`` in all (a dead reader
    never acknowledges; a reader that leaves counts as having acknowledged). ``bounds``: id(writer) -> a smaller
    bound of its own."""
    end = time.monotonic() + timeout
    for writer in writers:
        left = end - time.monotonic()
        if bounds and id(writer) in bounds:
            left = min(left, bounds[id(writer)])
        if left <= 0:
            break
        try:
            writer.wait_for_all_acked(Duration(nanoseconds=int(left * 1e9)))
        except Exception:  # noqa: BLE001 - a context already shut down: nothing to wait for
            break
