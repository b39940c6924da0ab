"""How plant and controller look at their input topic's publishers (hdd_common.ros.trusted_topic), with a stand-in
node and subscription in place of rclpy's."""
from __future__ import annotations

from types import SimpleNamespace

from hdd_common.commander_guard import SECOND, TRUSTED, UNKNOWN_NAME
from hdd_common.ros.loop_transport import IntraProcessBus
from hdd_common.ros.trusted_topic import TrustedTopic


def info(node: str, gid: int) -> SimpleNamespace:
    return SimpleNamespace(node_name=node, node_namespace="/", endpoint_gid=[1, 15, gid])


class Graph:
    """What rclpy's node and raw subscription answer: the listed publishers and the writers matched."""

    def __init__(self) -> None:
        self.listed: list[SimpleNamespace] = []
        self.matched = 0
        self.handle = self  # a raw subscription's handle counts the matched writers too
        self.lists = 0

    def get_publishers_info_by_topic(self, topic: str) -> list[SimpleNamespace]:
        assert topic == "/hdd/command"
        self.lists += 1
        return list(self.listed)

    def get_publisher_count(self) -> int:
        return self.matched


def test_judges_the_listed_publishers_with_the_matched_count():
    graph = Graph()
    commanders = TrustedTopic(graph, "/hdd/command", graph, bus_fed=False)
    graph.listed, graph.matched = [info("hdd_controller", 0xAA)], 1
    assert commanders.matched_now() == 1
    verdict = commanders.judge()
    assert verdict.kind == TRUSTED and commanders.binding.matched == 1
    assert commanders.binding.trusted.label() == "/hdd_controller gid=01.0f.aa"
    graph.matched = 2  # a second writer matched before the graph lists it
    verdict = commanders.judge()
    assert verdict.kind == SECOND and verdict.unlisted == 1
    commanders.release()
    assert commanders.binding.trusted is None and commanders.binding.matched == -1


def test_a_look_waits_for_the_names_of_a_new_fault():
    graph = Graph()
    commanders = TrustedTopic(graph, "/hdd/command", graph, bus_fed=False)
    graph.listed, graph.matched = [info("hdd_controller", 0xAA)], 1
    commanders.look()
    graph.listed, graph.matched = [info("hdd_controller", 0xAA), info(UNKNOWN_NAME, 0xBB)], 2
    lists = graph.lists
    first = commanders.look(naming_timeout=0.0)  # no time to wait: reported as seen
    assert first.kind == SECOND and not first.fully_named and graph.lists == lists + 2
    graph.listed[1] = info("rogue", 0xBB)
    named = commanders.look(2)
    assert named.kind == SECOND and named.fully_named and named.others[0].node == "rogue"


def test_composed_the_graph_is_listed_without_a_matched_count():
    graph = Graph()
    bus = IntraProcessBus()
    subscription = bus.subscribe("/hdd/command", lambda data: None)
    commanders = TrustedTopic(graph, "/hdd/command", subscription, bus_fed=True)
    graph.listed = [info("hdd_controller", 0xAA), info("rogue", 0xBB)]
    verdict = commanders.judge(5)
    assert verdict.kind == "several_publishers" and verdict.unlisted == 0 and commanders.binding.matched == -1
