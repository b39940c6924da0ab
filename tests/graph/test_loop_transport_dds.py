"""LoopPublisher and the loop subscriptions on real rclpy objects: the direct handle calls (publish_raw,
get_publisher_count; hdd_common.ros.loop_transport's docstring) do what rclpy's wrappers do."""
from __future__ import annotations

import time

from hdd_common.ros import wire
from hdd_common.ros.loop_transport import LoopPublisher, create_loop_subscription, matched_writer_count
from hdd_interfaces.msg import Measurement
from rclpy.qos import QoSProfile, ReliabilityPolicy


def test_loop_publisher_and_matched_count_through_the_handles(ros_domain) -> None:
    import rclpy
    from rclpy.experimental import EventsExecutor
    from rclpy.serialization import deserialize_message

    context = rclpy.Context()
    rclpy.init(args=[], context=context)
    qos = QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE)
    got: list[bytes] = []
    try:
        reader = rclpy.create_node("loop_reader", context=context)
        writer = rclpy.create_node("loop_writer", context=context)
        sub = create_loop_subscription(reader, Measurement, "/t/measurement", got.append, qos)
        count = matched_writer_count(sub)
        assert count() == sub.get_publisher_count() == 0
        pub = LoopPublisher(writer, Measurement, "/t/measurement", qos, lock_step=True)
        executor = EventsExecutor(context=context)
        executor.add_node(reader)
        executor.add_node(writer)
        deadline = time.monotonic() + 60
        while count() < 1 or pub.get_subscription_count() < 1:  # matching is the middleware's event
            assert time.monotonic() < deadline, "reader and writer never matched"
            executor.spin_once(timeout_sec=0.05)
        assert count() == sub.get_publisher_count() == 1
        sent = [wire.encode_measurement(0, 50_000 * k, k, 5e-5, 1e-7 * k) for k in range(5)]
        for data in sent:
            assert pub.wanted()
            pub.publish(data)
        while len(got) < len(sent):
            assert time.monotonic() < deadline, f"{len(got)} of {len(sent)} messages arrived"
            executor.spin_once(timeout_sec=0.05)
        assert got == sent  # raw bytes, in order
        msg = deserialize_message(got[3], Measurement)  # and rclpy reads them as the message type
        assert (msg.sample, msg.y, msg.stamp.nanosec) == (3, 3e-7, 150_000)
        executor.shutdown()
    finally:
        context.try_shutdown()
