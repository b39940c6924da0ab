"""IntraProcessBus / LoopPublisher (composed mode's in-process delivery) with stand-ins for rclpy's objects."""
from __future__ import annotations

import pytest

from hdd_common.ros import loop_transport
from hdd_common.display import DisplayGate
from hdd_common.ros.loop_transport import IntraProcessBus, LoopPublisher, create_loop_subscription


class FakeTimer:
    def __init__(self, callback) -> None:
        self.callback, self.canceled, self.resets = callback, False, 0

    def cancel(self) -> None:
        self.canceled = True

    def is_canceled(self) -> bool:
        return self.canceled

    def reset(self) -> None:
        self.canceled, self.resets = False, self.resets + 1

    def fire(self) -> None:  # what the executor does when the armed timer is due
        assert not self.canceled
        self.callback()


class FakeDdsPublisher:
    def __init__(self, topic: str) -> None:
        self.topic, self.sent, self.external = topic, [], 0

    def publish(self, data: bytes) -> None:
        self.sent.append(data)

    @property
    def handle(self) -> FakeDdsPublisher:  # rclpy's Publisher.handle: the rcl publisher, which has publish_raw
        return self

    def publish_raw(self, data: bytes) -> None:
        self.sent.append(data)

    def get_subscription_count(self) -> int:
        return self.external


class FakeNode:
    def __init__(self) -> None:
        self.timers: list[FakeTimer] = []
        self.publishers: dict[str, FakeDdsPublisher] = {}

    def create_timer(self, period: float, callback) -> FakeTimer:
        self.timers.append(FakeTimer(callback))
        return self.timers[-1]

    def create_publisher(self, msg_type, topic: str, qos) -> FakeDdsPublisher:
        self.publishers[topic] = FakeDdsPublisher(topic)
        return self.publishers[topic]


def _ping_pong(n: int):
    """A two-topic lock-step on the bus: 'plant' answers each command with the next measurement and a state."""
    bus, node = IntraProcessBus(), FakeNode()
    bus.attach(node)
    meas, state = LoopPublisher(node, object, "/m", None, bus), LoopPublisher(node, object, "/s", None, bus)
    cmd = LoopPublisher(node, object, "/c", None, bus)
    log: list[tuple[str, bytes]] = []

    def send(pub: LoopPublisher, data: bytes) -> None:
        if pub.wanted():
            pub.publish(data)

    def plant_publish(k: int) -> None:
        send(meas, b"m%d" % k)
        send(state, b"s%d" % k)  # published after y, inside the same callback

    def on_cmd(data: bytes) -> None:
        k = int(data[1:]) + 1
        if k < n:
            plant_publish(k)

    create_loop_subscription(node, object, "/m", lambda d: send(cmd, b"c" + d[1:]), None, bus)
    create_loop_subscription(node, object, "/c", on_cmd, None, bus)
    for topic in ("/m", "/s", "/c"):
        create_loop_subscription(node, object, topic, lambda d, t=topic: log.append((t, d)), None, bus)
    return bus, node, plant_publish, log


def test_bus_delivers_in_publish_order_without_nesting() -> None:
    bus, node, plant_publish, log = _ping_pong(5)
    timer = node.timers[0]
    plant_publish(0)  # outside the pump: only queued, the timer is armed
    assert log == [] and not timer.canceled
    timer.fire()
    # A callback's publishes all come before what its subscribers publish in answer: s0 before c0.
    expected = []
    for k in range(5):
        expected += [("/m", b"m%d" % k), ("/s", b"s%d" % k), ("/c", b"c%d" % k)]
    assert log == expected
    assert timer.canceled  # queue empty: the pump sleeps until the next outside publish


def test_pump_gives_the_executor_its_turn(monkeypatch) -> None:
    monkeypatch.setattr(loop_transport, "PUMP_SLICE_S", 0.0)  # every check of the clock ends the slice
    bus, node, plant_publish, log = _ping_pong(1000)
    timer = node.timers[0]
    plant_publish(0)
    timer.fire()
    assert 0 < len(log) < 3000 and not timer.canceled  # stopped early and re-armed itself
    slices = 1
    while not timer.canceled:
        timer.fire()
        slices += 1
    assert len(log) == 3000 and slices > 10
    assert [d for t, d in log if t == "/c"] == [b"c%d" % k for k in range(1000)]  # none lost, none doubled


def _send(pub: LoopPublisher, data: bytes) -> bool:
    if pub.wanted():
        pub.publish(data)
        return True
    return False


def test_loop_publisher_goes_on_dds_only_for_outside_subscribers() -> None:
    bus, node = IntraProcessBus(), FakeNode()
    pub = LoopPublisher(node, object, "/m", None, bus, lock_step=True)  # lock-step or not: same on the bus
    dds = node.publishers["/m"]
    got: list[bytes] = []
    create_loop_subscription(node, object, "/m", got.append, None, bus)  # no timer: delivered at once
    _send(pub, b"a")
    assert got == [b"a"] and dds.sent == []
    dds.external = 1  # an outside subscriber matches: seen at the next check
    for i in range(loop_transport.EXTERNAL_CHECK_PERIOD):
        _send(pub, b"%d" % i)
    assert dds.sent and dds.sent[-1] == b"%d" % (loop_transport.EXTERNAL_CHECK_PERIOD - 1)
    assert len(got) == 1 + loop_transport.EXTERNAL_CHECK_PERIOD
    assert pub.get_subscription_count() == 2  # one outside + one in-process


def test_unsubscribed_recorded_only_topic_is_skipped_until_a_reader_matches() -> None:
    node = FakeNode()
    state = LoopPublisher(node, object, "/s", None, None)
    dds = node.publishers["/s"]
    assert not _send(state, b"0")  # nobody listens: not even encoded by the node
    for i in range(1, loop_transport.EXTERNAL_CHECK_PERIOD):
        assert not _send(state, b"%d" % i)
    dds.external = 1
    assert _send(state, b"late")  # found at the next re-check
    assert dds.sent == [b"late"]


def test_lock_step_topic_always_goes_out_over_dds() -> None:
    node = FakeNode()
    meas = LoopPublisher(node, object, "/m", None, None, lock_step=True)
    for i in range(3):  # no reader matched (a controller restarting): still sent, so it gets y at once
        assert _send(meas, b"%d" % i)
    assert node.publishers["/m"].sent == [b"0", b"1", b"2"]


class FakeClock:
    def __init__(self) -> None:
        self.now = 0.0

    def __call__(self) -> float:
        return self.now


def test_display_gate_lets_through_at_most_rate_samples_per_second_of_wall_time() -> None:
    clock = FakeClock()
    gate = DisplayGate(10.0, clock)  # one sample per 0.1 s at most
    due = []
    for t in (0.0, 0.05, 0.0999, 0.1, 0.12, 0.35, 0.36, 0.449, 0.451):
        clock.now = t
        due.append(gate.tick())
    # from each mirrored sample's time on, never from a missed deadline: no burst after the stall to 0.35
    assert due == [True, False, False, True, False, True, False, False, True]
    gate.set_rate(0.0)
    clock.now = 10.0
    assert not gate.tick() and not gate.due
    for bad in (-1.0, 1000.5, float("nan")):
        with pytest.raises(ValueError, match="display_rate must be 0-1000 Hz"):
            gate.set_rate(bad)


def test_display_mirror_gets_the_same_bytes_only_when_due_and_read() -> None:
    clock = FakeClock()
    gate = DisplayGate(10.0, clock)
    node = FakeNode()
    state = LoopPublisher(node, object, "/hdd/plant_state", None, None, display=gate)
    meas = LoopPublisher(node, object, "/hdd/measurement", None, None, lock_step=True, display=gate)
    dds_state, mirror_state = node.publishers["/hdd/plant_state"], node.publishers["/hdd/_display/plant_state"]
    mirror_meas = node.publishers["/hdd/_display/measurement"]

    def sample(k: int, t: float) -> None:
        clock.now = t
        gate.tick()
        _send(meas, b"m%d" % k)
        _send(state, b"s%d" % k)

    sample(0, 0.0)  # due, but nobody reads the mirrors: nothing mirrored, the state not even encoded
    assert mirror_meas.sent == [] and mirror_state.sent == [] and dds_state.sent == []
    mirror_meas.external = mirror_state.external = 1  # a live view reads both mirrors
    for k, t in enumerate((0.01, 0.2, 0.25, 0.31, 0.32), start=1):
        sample(k, t)
    # the same samples on both mirrors (one gate per node), the loop topic's own readers untouched
    assert mirror_meas.sent == [b"m2", b"m4"] and mirror_state.sent == [b"s2", b"s4"]
    assert dds_state.sent == []  # the recorded-only topic still has no reader of its own: not sent there
    assert node.publishers["/hdd/measurement"].sent == [b"m%d" % k for k in range(6)]  # lock-step: every sample
    sample(6, 0.5)
    mirror_state.external = 0  # the live view went away: seen at the next mirrored sample
    sample(7, 0.7)
    assert mirror_state.sent == [b"s2", b"s4", b"s6"] and mirror_meas.sent[-1] == b"m7"
