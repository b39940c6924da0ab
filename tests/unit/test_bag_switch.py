"""The recorder's --serve protocol (hdd_tools.standins.bag_switch): requests in, answers out, without ROS."""
from __future__ import annotations

import io
import threading
from pathlib import Path

from hdd_tools.standins.bag_switch import (CLOSE_REQUEST, CLOSED, ERROR, IDLE, RECORDING, BagSwitch, parse_reply,
                                           request_line)


class _Done:
    def __init__(self) -> None:
        self.event = threading.Event()
        self.code: int | None = None

    def done(self) -> bool:
        return self.event.is_set()

    def set_result(self, code: int) -> None:
        self.code = code
        self.event.set()


class _Node:
    """What BagSwitch uses of a RecorderNode: ``writer`` (None between bags), ``open_bag`` and ``done``."""

    def __init__(self, refuse: str = "") -> None:
        self.writer: object | None = None
        self.opened: list[tuple[str, str | None, int]] = []
        self.refuse = refuse
        self.done = _Done()
        self.close_requested = False

    def open_bag(self, out: str, run_info: str | None, expect: int, custom_data: list[str]) -> None:
        if self.refuse and self.refuse in out:
            raise OSError(f"cannot write {out}")
        self.opened.append((out, run_info, expect))
        self.writer = object()


def serve(node: _Node, text: str) -> list[tuple[str, str, int]]:
    replies = io.StringIO()
    switch = BagSwitch(node, io.StringIO(text), replies)
    switch.thread.join(10)
    assert node.done.done() and node.done.code == 0  # end of stdin ends the recorder
    return [parse_reply(line) for line in replies.getvalue().splitlines()]


def test_a_request_opens_the_bag_and_is_answered_once_it_records():
    node = _Node()
    replies = serve(node, request_line(Path("runs/a/bag"), Path("runs/a/run_info.json"), 600))
    assert node.opened == [("runs/a/bag", "runs/a/run_info.json", 600)]
    assert replies == [(RECORDING, "runs/a/bag", 0)]


def test_no_second_bag_while_one_is_open_and_bad_requests_are_refused_with_a_reason():
    node = _Node(refuse="readonly")
    text = (request_line(Path("/readonly/bag"), None, 5) + "not json\n" + '{"run_info": null}\n'
            + request_line(Path("a"), None, 5) + request_line(Path("b"), None, 5))
    replies = serve(node, text)
    assert [r[0] for r in replies] == [ERROR, ERROR, ERROR, RECORDING, ERROR], replies
    assert "cannot write /readonly/bag" in replies[0][1]
    assert "a bag is still open" in replies[4][1] and node.opened == [("a", None, 5)]


def test_a_closed_bag_is_reported_with_its_code_and_paths_with_spaces_survive():
    node = _Node()
    replies = io.StringIO()
    switch = BagSwitch(node, io.StringIO(""), replies)
    switch.thread.join(10)
    switch.closed(Path("/tmp/a run/bag"), 3)
    assert parse_reply(replies.getvalue()) == (CLOSED, "/tmp/a run/bag", 3)
    assert parse_reply("[INFO] something else\n") == ("", "[INFO] something else\n", 0)


def test_a_close_request_is_left_to_the_node_which_answers_idle():
    node = _Node()
    replies = io.StringIO()
    switch = BagSwitch(node, io.StringIO(request_line(Path("a"), None, 5) + CLOSE_REQUEST), replies)
    switch.thread.join(10)
    assert node.close_requested  # the recorder's executor closes the bag (it writes the messages), then:
    switch.closed(Path("a"), 0)
    switch.idle()
    assert [parse_reply(line)[0] for line in replies.getvalue().splitlines()] == [RECORDING, CLOSED, IDLE]
