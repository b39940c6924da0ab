"""How the loop nodes move their per-sample messages: serialized CDR bytes (hdd_common.ros.wire), over DDS or in-process.

Multi-process graph: a LoopPublisher publishes the bytes raw on DDS and loop subscriptions are raw DDS
subscriptions (no rclpy message objects on the hot path). A recorded-only topic nobody subscribes to (the states and
/clock when nothing records) is neither encoded nor published: ``wanted()`` re-checks the matched readers every
EXTERNAL_CHECK_PERIOD samples, so a late subscriber is served from within ~1000 samples. The lock-step topics
(measurement, command) always go out.

Composed mode (all nodes in one process): rclpy has no intra-process transport, so the nodes share an
IntraProcessBus, rclpy's counterpart of rclcpp's ``use_intra_process_comms``: a message published on a loop topic
is handed to the in-process subscribers of that topic without the middleware, and goes on DDS too only while a
subscriber outside the process is matched (the same EXTERNAL_CHECK_PERIOD re-check). The DDS publishers exist either way, so the graph (topic
names, types, QoS) looks the same from outside.

Delivery is queued, never nested, so every subscriber sees each topic's messages in publish order and a callback
finishes all its publishes before the next delivery: a publish only appends to the queue. The pump runs in a timer
callback of the executor (re-armed by a publish made outside the pump), hands out queued messages in order (what
the callbacks publish joins the queue) until it is empty, and every PUMP_SLICE_S gives the executor its turn
(parameter services, timers) by re-arming the timer.

The per-message calls into rclpy skip its wrappers: rclpy's Publisher.publish and Subscription.get_publisher_count
each enter the handle's use-count context (``with self.handle``, which keeps another thread from destroying it
mid-call) and check the message type, ~2 us a call on the loop's critical path, ~8 us a round trip. A loop node's
publishers and subscriptions are used and destroyed only in its executor's thread, so the loop calls the handle's
``publish_raw`` and ``get_publisher_count`` directly (the same rcl calls).

Display mirrors (hdd_common.display): given a DisplayGate, a LoopPublisher also publishes the samples the gate
lets through on the topic's mirror /hdd/_display/<name>, best effort with a history of one, only while a reader of
the mirror is matched (checked at each mirrored sample, i.e. at most display_rate times a second). A live view
reads the mirrors, never the loop topics, so it costs the loop a few hundred publishes a second, not a delivery
per sample per topic.
"""
from __future__ import annotations

import time
from collections import deque
from collections.abc import Callable
from typing import Any

from hdd_common.display import DisplayGate, display_topic

EXTERNAL_CHECK_PERIOD = 1024  # publishes between two get_subscription_count() calls (~2 us each)
PUMP_SLICE_S = 0.01  # longest run of deliveries before the executor gets its turn

Callback = Callable[[bytes], None]


class IntraProcessBus:
    """In-process delivery of serialized loop messages between the nodes of one process (one executor)."""

    def __init__(self) -> None:
        self._subscribers: dict[str, list[Callback]] = {}
        self._publishers: dict[str, int] = {}
        self._queue: deque[tuple[list[Callback], bytes]] = deque()
        self._pumping = False
        self._resume_timer: Any = None

    def attach(self, node: Any) -> None:
        """Give the bus the node whose timer runs the pump (call once, any node on the executor; until then
        publishes are delivered at once, nested)."""
        if self._resume_timer is None:
            self._resume_timer = node.create_timer(1e-5, self._resume)
            self._resume_timer.cancel()

    def serves(self, topic: str) -> bool:
        """True when an in-process publisher of ``topic`` is on the bus."""
        return self._publishers.get(topic, 0) > 0

    def subscribers(self, topic: str) -> list[Callback]:
        """The live list of in-process callbacks of ``topic`` (shared, so later subscribers are seen)."""
        return self._subscribers.setdefault(topic, [])

    def add_publisher(self, topic: str) -> None:
        self._publishers[topic] = self._publishers.get(topic, 0) + 1

    def subscribe(self, topic: str, callback: Callback) -> BusSubscription:
        self.subscribers(topic).append(callback)
        return BusSubscription(self, topic, callback)

    def publish(self, subscribers: list[Callback], data: bytes) -> None:
        """Queue ``data`` for ``subscribers`` (a list from :meth:`subscribers`); outside the pump, wake it."""
        if subscribers:
            self._queue.append((subscribers, data))
            if not self._pumping:
                if self._resume_timer is None:
                    self._pump()
                elif self._resume_timer.is_canceled():
                    self._resume_timer.reset()

    def _resume(self) -> None:
        self._resume_timer.cancel()
        if not self._pumping:
            self._pump()

    def _pump(self) -> None:
        self._pumping = True
        queue = self._queue
        deadline = time.monotonic() + PUMP_SLICE_S
        n = 0
        try:
            while queue:
                subscribers, data = queue.popleft()
                for callback in subscribers:
                    callback(data)
                n += 1
                if not n & 63 and time.monotonic() > deadline:
                    break
        finally:
            self._pumping = False
        if queue and self._resume_timer is not None:
            self._resume_timer.reset()


class BusSubscription:
    """What a loop node keeps of an in-process subscription (the parts of rclpy's Subscription it uses)."""

    def __init__(self, bus: IntraProcessBus, topic: str, callback: Callback) -> None:
        self.bus, self.topic, self.callback = bus, topic, callback

    def get_publisher_count(self) -> int:
        return self.bus._publishers.get(self.topic, 0)  # the bus's own bookkeeping


class LoopPublisher:
    """Publishes the serialized messages of one loop topic: raw on DDS, and to the bus in composed mode."""

    def __init__(self, node: Any, msg_type: type, topic: str, qos: Any, bus: IntraProcessBus | None = None,
                 lock_step: bool = False, display: DisplayGate | None = None) -> None:
        """``lock_step``: a topic the loop itself runs on (measurement, command): over DDS it is always sent, so a
        (re)started peer gets it at once; the re-check skips only recorded-only topics and, in composed mode,
        the DDS copy of everything. ``display``: the node's gate of its display mirrors (None: no mirror)."""
        self.topic = topic
        self._gate = display
        self._mirror = None if display is None else node.create_publisher(msg_type, display_topic(topic),
                                                                          display_qos())
        self._mirror_now = False  # this sample goes to the mirror too (decided by wanted())
        self._always = lock_step and bus is None
        self.publisher = node.create_publisher(msg_type, topic, qos)
        self._publish_raw = self.publisher.handle.publish_raw  # rclpy's publish(bytes) minus its wrapper (above)
        self._bus = bus
        self._local: list[Callback] = bus.subscribers(topic) if bus is not None else []
        self._external = True
        self._countdown = 0
        if bus is not None:
            bus.add_publisher(topic)

    def wanted(self) -> bool:
        """True when a publish now would reach anyone: a matched reader outside the bus (re-checked every
        EXTERNAL_CHECK_PERIOD calls) or an in-process subscriber. Call it before encoding a message."""
        self._countdown -= 1
        if self._countdown <= 0:
            # A publish with no matched reader sends nothing but still costs rclpy ~4 us (and, on 2 cores, CPU
            # the peer's middleware threads need): the nodes skip encoding and publishing while nobody listens.
            self._external = self.publisher.get_subscription_count() > 0
            self._countdown = EXTERNAL_CHECK_PERIOD
        gate = self._gate
        if gate is not None:
            self._mirror_now = gate.due and self._mirror.get_subscription_count() > 0
            if self._mirror_now:
                return True
        return self._external or self._always or bool(self._local)

    def publish(self, data: bytes) -> None:
        """Send ``data`` to the readers :meth:`wanted` found: raw on DDS, and to the bus in composed mode."""
        if self._external or self._always:
            self._publish_raw(data)
        if self._bus is not None:
            self._bus.publish(self._local, data)
        if self._mirror_now:
            self._mirror_now = False
            self._mirror.publish(data)

    def get_subscription_count(self) -> int:
        """Matched subscribers: on DDS plus in-process."""
        return self.publisher.get_subscription_count() + len(self._local)

    def local_subscription_count(self) -> int:
        """In-process subscribers (composed mode)."""
        return len(self._local)

    def wait_for_all_acked(self, timeout: Any) -> bool:
        return self.publisher.wait_for_all_acked(timeout)


def display_qos() -> Any:
    """QoS of the display mirrors: best effort (a slow display can never hold the loop back) and only the latest
    message kept (a reader that polls gets the newest sample)."""
    from rclpy.qos import HistoryPolicy, QoSProfile, ReliabilityPolicy

    return QoSProfile(depth=1, history=HistoryPolicy.KEEP_LAST, reliability=ReliabilityPolicy.BEST_EFFORT)


def matched_writer_count(subscription: Any) -> Callable[[], int]:
    """The matched-publisher count of a loop subscription (from :func:`create_loop_subscription`) as a function to
    call per message: rclpy's Subscription.get_publisher_count without its wrapper (module docstring)."""
    if isinstance(subscription, BusSubscription):
        return subscription.get_publisher_count
    return subscription.handle.get_publisher_count


def create_loop_subscription(node: Any, msg_type: type, topic: str, callback: Callback, qos: Any,
                             bus: IntraProcessBus | None = None) -> Any:
    """A raw DDS subscription delivering ``bytes``, or an in-process one on ``bus`` (composed mode)."""
    if bus is not None:
        return bus.subscribe(topic, callback)
    return node.create_subscription(msg_type, topic, callback, qos, raw=True)
