"""ros2cli_lite.discovery.DiscoverySettle: when a CLI node's graph is taken as discovered (hand-made timelines)."""
from __future__ import annotations

from hdd_tools.standins.ros2cli_lite.discovery import (ANNOUNCEMENT_PERIOD_S, LIMIT_S, QUIET_S, DiscoverySettle,
                                                       GraphSnapshot, default_floor)

EMPTY = GraphSnapshot(frozenset({("_ros2cli_lite_1", "/")}), frozenset({("/parameter_events", ("x",))}),
                      frozenset(), 0)
TOPICS_ONLY = GraphSnapshot(EMPTY.nodes, EMPTY.topics | {("/hdd/command", ("hdd_interfaces/msg/VcmCommand",))},
                            frozenset(), 3)  # the controller's endpoints, its node name not yet known
FULL = GraphSnapshot(EMPTY.nodes | {("hdd_controller", "/")}, TOPICS_ONLY.topics, frozenset(), 0)


def _first_settled(rule: DiscoverySettle, timeline: list[tuple[float, GraphSnapshot]], step: float = 0.02) -> float:
    """Feed the snapshot in force at each poll time; the time at which the rule first says settled."""
    t = 0.0
    while t < 60.0:
        current = [snap for at, snap in timeline if at <= t][-1]
        if rule.update(t, current):
            return t
        t = round(t + step, 6)
    raise AssertionError("never settled")


def test_an_unchanged_empty_graph_waits_one_announcement_period() -> None:
    # A running node is heard at its next announcement (up to one period after we start): an empty graph at 0.5 s
    # (ros2cli's spin time) is no answer.
    assert default_floor() > ANNOUNCEMENT_PERIOD_S
    settled = _first_settled(DiscoverySettle(0.0), [(0.0, EMPTY)])
    assert default_floor() <= settled < default_floor() + 0.05


def test_a_node_heard_late_is_waited_for() -> None:
    # Measured shape: the controller's topics at 2.5 s, its node name 80 ms later.
    timeline = [(0.0, EMPTY), (2.5, TOPICS_ONLY), (2.58, FULL)]
    settled = _first_settled(DiscoverySettle(0.0), timeline)
    assert settled >= default_floor() and settled >= 2.58 + QUIET_S


def test_endpoints_of_an_unnamed_node_are_not_an_answer() -> None:
    # Unchanged for long, but endpoints without their node: waits until the names come (here at 5 s).
    timeline = [(0.0, TOPICS_ONLY), (5.0, FULL)]
    settled = _first_settled(DiscoverySettle(0.0), timeline)
    assert 5.0 + QUIET_S <= settled < 5.0 + QUIET_S + 0.05


def test_a_graph_that_never_settles_ends_at_the_limit() -> None:
    timeline = [(i * 0.1, FULL if i % 2 else TOPICS_ONLY) for i in range(1000)]
    assert _first_settled(DiscoverySettle(0.0), timeline) == LIMIT_S


def test_spin_time_sets_the_floor_and_settled_stays_settled() -> None:
    rule = DiscoverySettle(0.0, floor=1.0)
    assert not rule.update(0.0, FULL)
    assert not rule.update(0.9, FULL)  # quiet for long enough, but before the floor
    assert rule.update(1.0, FULL)
    assert rule.update(1.1, TOPICS_ONLY)  # settled once: a later change does not unsettle it
