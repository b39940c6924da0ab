"""A minimal Foxglove WebSocket protocol client (websockets' sync API), for tests, benchmarks and scripts.

It speaks the protocol of the Foxglove app: JSON text frames for control (serverInfo, advertise, subscribe,
getParameters, setParameters, parameterValues, status) and binary "message data" frames (opcode 0x01, uint32
subscription id, uint64 log time, payload). It does not decode payloads: that is the caller's business (a test
uses an independent CDR decoder).
"""
from __future__ import annotations

import json
import struct
import time
from dataclasses import dataclass, field

from websockets.sync.client import connect

SUBPROTOCOLS = ("foxglove.sdk.v1", "foxglove.websocket.v1")
_MESSAGE_DATA = 0x01
_DATA_HEADER = struct.Struct("<BIQ")
_TIME = 0x02  # u8 opcode, u64 server time [ns]
_TIME_FRAME = struct.Struct("<BQ")


@dataclass
class Received:
    topic: str
    log_time: int
    payload: bytes


@dataclass
class FoxgloveClient:
    url: str
    timeout: float = 30.0
    channels: dict[str, dict] = field(default_factory=dict)  # topic -> advertised channel
    server_info: dict = field(default_factory=dict)
    statuses: list[dict] = field(default_factory=list)
    parameter_updates: list[dict] = field(default_factory=list)  # parameterValues without a request id
    messages: list[Received] = field(default_factory=list)
    subprotocols: tuple[str, ...] = SUBPROTOCOLS  # offered, in order of preference

    def __post_init__(self) -> None:
        self._connection = connect(self.url, subprotocols=list(self.subprotocols), max_size=None,
                                   open_timeout=self.timeout)
        self.ws = self._connection.__enter__()  # websockets wants connect() entered as a context manager
        self.subprotocol = self.ws.subprotocol  # the one the server chose
        self.subscriptions: dict[int, str] = {}
        self.replies: dict[str, dict] = {}
        self.server_time: int | None = None  # last Time frame (Capability.Time)

    def close(self) -> None:
        self._connection.__exit__(None, None, None)

    def __enter__(self) -> FoxgloveClient:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    def pump(self, timeout: float) -> bool:
        """Handle one frame (False when none came within timeout)."""
        try:
            frame = self.ws.recv(timeout=timeout)
        except TimeoutError:
            return False
        if isinstance(frame, bytes):
            if frame[0] == _TIME:
                self.server_time = _TIME_FRAME.unpack(frame)[1]
                return True
            if frame[0] != _MESSAGE_DATA:
                return True
            _, sub_id, log_time = _DATA_HEADER.unpack_from(frame)
            if sub_id in self.subscriptions:
                self.messages.append(Received(self.subscriptions[sub_id], log_time, frame[_DATA_HEADER.size:]))
            return True
        msg = json.loads(frame)
        op = msg.get("op")
        if op == "serverInfo":
            self.server_info = msg
        elif op == "advertise":
            for channel in msg["channels"]:
                self.channels[channel["topic"]] = channel
        elif op == "status":
            self.statuses.append(msg)
        elif op == "parameterValues":
            if msg.get("id"):
                self.replies[msg["id"]] = msg
            else:
                self.parameter_updates.append(msg)
        return True

    def wait_for(self, condition, what: str, timeout: float | None = None) -> None:  # a callable
        """Handle frames until condition() holds; TimeoutError naming ``what`` otherwise."""
        deadline = time.monotonic() + (self.timeout if timeout is None else timeout)
        while not condition():
            left = deadline - time.monotonic()
            if left <= 0:
                raise TimeoutError(f"Foxglove client: no {what} within {timeout or self.timeout:g} s")
            self.pump(min(left, 0.5))

    def subscribe(self, topics: list[str]) -> list[int]:
        """Subscribe to the channels of these topics (once advertised); returns the subscription ids."""
        self.wait_for(lambda: all(t in self.channels for t in topics), f"advertisement of {topics}")
        subs = []
        for topic in topics:
            sub_id = max(self.subscriptions, default=0) + 1
            self.subscriptions[sub_id] = topic
            subs.append({"id": sub_id, "channelId": self.channels[topic]["id"]})
        self.ws.send(json.dumps({"op": "subscribe", "subscriptions": subs}))
        return [sub["id"] for sub in subs]

    def unsubscribe(self, subscription_ids: list[int]) -> None:
        """End these subscriptions (messages still in flight for them are dropped on arrival)."""
        for sub_id in subscription_ids:
            self.subscriptions.pop(sub_id, None)
        self.ws.send(json.dumps({"op": "unsubscribe", "subscriptionIds": list(subscription_ids)}))

    def _request(self, payload: dict) -> dict:
        request_id = f"req{len(self.replies) + len(self.statuses) + time.monotonic_ns()}"
        self.ws.send(json.dumps({**payload, "id": request_id}))
        self.wait_for(lambda: request_id in self.replies, f"answer to {payload['op']}")
        return self.replies.pop(request_id)

    def get_parameters(self, names: list[str]) -> dict[str, object]:
        """name -> value ({} of names the server does not know)."""
        reply = self._request({"op": "getParameters", "parameterNames": names})
        return {p["name"]: p.get("value") for p in reply["parameters"]}

    def set_parameters(self, values: dict[str, object]) -> dict[str, object]:
        """Set; returns name -> value as the server reports it afterwards."""
        params = [{"name": name, "value": value, **({"type": "float64"} if isinstance(value, float) else {})}
                  for name, value in values.items()]
        reply = self._request({"op": "setParameters", "parameters": params})
        return {p["name"]: p.get("value") for p in reply["parameters"]}
