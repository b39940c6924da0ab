"""The live view serves clients of both Foxglove WebSocket subprotocols; one offering only `foxglove.websocket.v1`
(foxglove_bridge 2.x's clients, Lichtblick, PlotJuggler's plugin) receives the loop topics.

A real live view process and a loop started as a user does (`ros2 run` of plant and controller, our ros2cli_lite),
on the test's domain. Oracles: the subprotocol the client offered, the channels' topic names and types, and the
messages' own sample indices (increasing, as decimated samples of one run).
"""
from __future__ import annotations

import os
import socket

import pytest

pytest.importorskip("rclpy")
pytest.importorskip("foxglove")
from graph_helpers import ros2cli_lite, start_logged, stop_groups
from hdd_tools.rostools.live_view.channels import LOOP_TYPES
from hdd_tools.rostools.live_view.launch import start_live_view
from hdd_tools.rostools.live_view.subprotocols import LEGACY_SUBPROTOCOL
from hdd_tools.rostools.live_view.ws_client import FoxgloveClient
from mcap.records import Schema
from mcap_ros2.decoder import DecoderFactory


def _handshake_status(url: str, protocols: str | None) -> bytes:
    host, port = url.removeprefix("ws://").rsplit(":", 1)
    with socket.create_connection((host, int(port)), timeout=30) as sock:
        lines = [b"GET / HTTP/1.1", f"Host: {host}:{port}".encode(), b"Upgrade: websocket", b"Connection: Upgrade",
                 b"Sec-WebSocket-Key: dGhlIHNhbXBsZSBub25jZQ==", b"Sec-WebSocket-Version: 13"]
        if protocols is not None:
            lines.append(f"Sec-WebSocket-Protocol: {protocols}".encode())
        sock.sendall(b"\r\n".join(lines) + b"\r\n\r\n")
        data = b""
        while b"\r\n" not in data:
            chunk = sock.recv(4096)
            if not chunk:
                break
            data += chunk
        return data.split(b"\r\n", 1)[0]


def test_legacy_subprotocol_client_receives_the_loop_topics(ros_domain, tmp_path):
    live = start_live_view(tmp_path / "live_view.log", ["--port", "0", "--http-port", "-1"])
    env = dict(os.environ, HDD_FORCE_ROS2CLI_LITE="1")
    procs = []
    try:
        assert _handshake_status(live.ws_url, LEGACY_SUBPROTOCOL) == b"HTTP/1.1 101 Switching Protocols"
        assert _handshake_status(live.ws_url, "graphql-ws").startswith(b"HTTP/1.1 400")  # the SDK's refusal
        with FoxgloveClient(live.ws_url, timeout=60.0, subprotocols=(LEGACY_SUBPROTOCOL,)) as client:
            assert client.subprotocol == LEGACY_SUBPROTOCOL
            client.subscribe(list(LOOP_TYPES))
            for name, args in (("controller", ["run", "hdd_controller_pkg", "pd"]),
                               ("plant", ["run", "hdd_plant_pkg", "plant", "--ros-args", "-p",
                                          "num_samples:=2000000000"])):
                procs.append(start_logged(ros2cli_lite(*args), tmp_path / f"{name}.log", env))
            client.wait_for(lambda: all(sum(m.topic == t for m in client.messages) >= 5 for t in LOOP_TYPES),
                            "five messages of each loop topic", timeout=180)
            factory = DecoderFactory()
            for schema_id, topic in enumerate(LOOP_TYPES, start=1):
                channel = client.channels[topic]
                assert (channel["encoding"], channel["schemaName"]) == ("cdr", LOOP_TYPES[topic])
                decode = factory.decoder_for("cdr", Schema(id=schema_id, data=channel["schema"].encode(),
                                                           encoding="ros2msg", name=channel["schemaName"]))
                samples = [decode(m.payload).sample for m in client.messages if m.topic == topic]
                assert all(b > a for a, b in zip(samples, samples[1:])), (topic, samples)
    finally:
        stop_groups(procs)
        assert live.stop() == 0, live.log.read_text()
