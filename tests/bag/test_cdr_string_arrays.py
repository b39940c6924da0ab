"""The bag decoder reads string sequences (FaultEvent.publishers) as rclpy serialises them."""
from __future__ import annotations

import pytest

rclpy_serialization = pytest.importorskip("rclpy.serialization")
fault_msgs = pytest.importorskip("hdd_interfaces.msg")

from hdd_tools.bag.cdr import CdrError, decode_columns
from hdd_tools.bag.msgdefs import message_definition, parse_definition


def _payloads(*lists: list[str]) -> list[bytes]:
    out = []
    for i, publishers in enumerate(lists):
        msg = fault_msgs.FaultEvent(sample=i, node="hdd_plant", kind="second_publisher", action="stop",
                                    detail="d" * i, publishers=publishers)
        out.append(rclpy_serialization.serialize_message(msg))
    return out


def test_string_sequences_decode_per_message() -> None:
    lists = [[], ["/hdd_controller gid=01.02"], ["/a gid=1", "/rogue gid=2", ""]]
    defs = parse_definition("hdd_interfaces/msg/FaultEvent", message_definition("hdd_interfaces/msg/FaultEvent"))
    cols = decode_columns("hdd_interfaces/msg/FaultEvent", defs, _payloads(*lists))
    assert [list(v) for v in cols["publishers"]] == lists
    assert cols["sample"].tolist() == [0, 1, 2] and list(cols["detail"]) == ["", "d", "dd"]
    # what follows the sequence is read at the right place
    assert list(cols["kind"]) == ["second_publisher"] * 3


def test_truncated_string_sequence_is_refused() -> None:
    payload = _payloads(["/a gid=1", "/rogue gid=2"])[0]
    defs = parse_definition("hdd_interfaces/msg/FaultEvent", message_definition("hdd_interfaces/msg/FaultEvent"))
    with pytest.raises(CdrError, match="shorter"):
        decode_columns("hdd_interfaces/msg/FaultEvent", defs, [payload[:-12]])
