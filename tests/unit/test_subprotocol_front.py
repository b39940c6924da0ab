"""live_view.subprotocols: which handshakes the front rewrites for the Foxglove SDK's server, and how."""
from __future__ import annotations

from hdd_tools.rostools.live_view.subprotocols import (LEGACY_SUBPROTOCOL, SDK_SUBPROTOCOL, offered_subprotocols,
                                                       rewrite_request, rewrite_response)


def _request(*protocol_headers: str) -> bytes:
    lines = ["GET / HTTP/1.1", "Host: 127.0.0.1:8765", "Upgrade: websocket", "Connection: Upgrade",
             "Sec-WebSocket-Key: dGhlIHNhbXBsZSBub25jZQ==", "Sec-WebSocket-Version: 13",
             *(f"Sec-WebSocket-Protocol: {value}" for value in protocol_headers)]
    return ("\r\n".join(lines) + "\r\n\r\n").encode()


def test_a_legacy_only_offer_is_rewritten_both_ways() -> None:
    head, legacy = rewrite_request(_request(LEGACY_SUBPROTOCOL))
    assert legacy
    assert offered_subprotocols(head) == [SDK_SUBPROTOCOL]
    assert head.endswith(b"\r\n\r\n") and head.count(b"\r\n\r\n") == 1
    assert head.replace(SDK_SUBPROTOCOL.encode(), LEGACY_SUBPROTOCOL.encode()) == _request(LEGACY_SUBPROTOCOL)
    answer = (b"HTTP/1.1 101 Switching Protocols\r\nupgrade: websocket\r\nconnection: Upgrade\r\n"
              b"sec-websocket-accept: s3pPLMBiTxaQ9kYGzzhZRbK+xOo=\r\nsec-websocket-protocol: foxglove.sdk.v1\r\n\r\n")
    assert rewrite_response(answer) == answer.replace(b"foxglove.sdk.v1", b"foxglove.websocket.v1")


def test_offers_the_sdk_accepts_or_refuses_are_left_alone() -> None:
    for offer in ([f"{SDK_SUBPROTOCOL}, {LEGACY_SUBPROTOCOL}"], [LEGACY_SUBPROTOCOL, SDK_SUBPROTOCOL],
                  ["graphql-ws"], []):
        request = _request(*offer)
        assert rewrite_request(request) == (request, False), offer


def test_offers_are_read_across_headers_and_case() -> None:
    request = _request("a, foxglove.websocket.v1", "b").replace(b"Sec-WebSocket-Protocol", b"sec-websocket-PROTOCOL")
    assert offered_subprotocols(request) == ["a", LEGACY_SUBPROTOCOL, "b"]
    head, legacy = rewrite_request(request)
    assert legacy and offered_subprotocols(head) == [SDK_SUBPROTOCOL]
