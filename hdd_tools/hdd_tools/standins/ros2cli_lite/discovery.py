"""When a fresh CLI node's view of the graph is complete enough to answer: discovery settled, not a fixed spin time.

A new DDS participant learns of the participants already running from their announcements. With discovery limited
to this host (ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST, set by env.sh) a running node was measured to show up 0-2.7 s
after a CLI node started, even idle: it is heard at its next periodic announcement, and Fast DDS announces every
3 s (its default announcement period). Its topics then arrive at once, and its node names a moment later (they come
on /ros_discovery_info, matched to the endpoints by GID). A 0.5 s spin time (ros2cli's default) therefore returned
an empty or partial graph, and so did a daemon asked right after it started.

The graph is taken as discovered once, all together:
- at least ``floor`` seconds have passed since the CLI node started: one announcement period by default, so that
  every running participant has announced itself once (``--spin-time`` sets another floor);
- nothing in it (nodes, topics with their types, services) changed for ``QUIET_S``;
- every endpoint found belongs to a node that is known by name (the node names of a participant come after its
  endpoints: a graph with endpoints of an unnamed node is half-way);
or after ``limit`` seconds whatever the graph holds (a graph that never stops changing).
The rule itself (:class:`DiscoverySettle`) takes snapshots and times and imports no rclpy; :func:`wait_settled`
polls a node's graph with it.
"""
from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import dataclass

ANNOUNCEMENT_PERIOD_S = 3.0  # Fast DDS's default participant announcement period (leaseDuration_announcementperiod)
QUIET_S = 0.5  # no change for this long ...
SETTLE_MARGIN_S = 0.5  # ... after at least the announcement period and this margin (the loaded 2-core machine)
LIMIT_S = 10.0  # the longest wait, whatever the graph does
POLL_S = 0.02
UNKNOWN_NODE_NAME = "_NODE_NAME_UNKNOWN_"  # rmw_dds_common's name for an endpoint whose node is not known yet


@dataclass(frozen=True)
class GraphSnapshot:
    nodes: frozenset[tuple[str, str]]  # (name, namespace)
    topics: frozenset[tuple[str, tuple[str, ...]]]
    services: frozenset[tuple[str, tuple[str, ...]]]
    unnamed_endpoints: int  # endpoints whose node is not known yet


def default_floor() -> float:
    return ANNOUNCEMENT_PERIOD_S + SETTLE_MARGIN_S


class DiscoverySettle:
    """Fed graph snapshots with their (monotonic) times; ``settled`` once the rule of the module docstring holds."""

    def __init__(self, started: float, floor: float | None = None, quiet: float = QUIET_S,
                 limit: float = LIMIT_S) -> None:
        self.started = started
        self.floor = default_floor() if floor is None else max(floor, 0.0)
        self.quiet = quiet
        self.limit = max(limit, self.floor)
        self.last: GraphSnapshot | None = None
        self.changed = started
        self.settled = False

    def update(self, now: float, snapshot: GraphSnapshot) -> bool:
        if snapshot != self.last:
            self.last, self.changed = snapshot, now
        age = now - self.started
        self.settled = self.settled or age >= self.limit or (
            age >= self.floor and now - self.changed >= self.quiet and snapshot.unnamed_endpoints == 0)
        return self.settled


def snapshot(node) -> GraphSnapshot:
    """The graph as ``node`` sees it now."""
    topics = frozenset((name, tuple(types)) for name, types in node.get_topic_names_and_types())
    unnamed = 0
    for name, _ in topics:
        for info in (*node.get_publishers_info_by_topic(name), *node.get_subscriptions_info_by_topic(name)):
            unnamed += info.node_name == UNKNOWN_NODE_NAME
    return GraphSnapshot(frozenset(node.get_node_names_and_namespaces()), topics,
                         frozenset((name, tuple(types)) for name, types in node.get_service_names_and_types()),
                         unnamed)


def wait_settled(node, started: float, floor: float | None = None,
                 clock: Callable[[], float] = time.monotonic, sleep: Callable[[float], None] = time.sleep) -> float:
    """Poll ``node``'s graph until discovery settled (DiscoverySettle; ``started``: when the node was created).
    Returns the seconds waited."""
    rule = DiscoverySettle(started, floor)
    begin = clock()
    while not rule.update(clock(), snapshot(node)):
        sleep(POLL_S)
    return clock() - begin
