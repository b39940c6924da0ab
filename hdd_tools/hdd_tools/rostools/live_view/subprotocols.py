"""A TCP front for the Foxglove SDK's WebSocket server that also accepts clients offering `foxglove.websocket.v1`.

The Foxglove SDK (and foxglove_bridge 3.x, built on it) answers a WebSocket handshake only when the client offers the
subprotocol `foxglove.sdk.v1`, and refuses any other with HTTP 400 (rust/foxglove/src/websocket/handshake.rs). The
clients of the Foxglove WebSocket protocol before it (foxglove_bridge 2.x's, Lichtblick, PlotJuggler's Foxglove
bridge plugin, the ws-protocol libraries) offer `foxglove.websocket.v1`, the same protocol (docs/spec.md of
foxglove/ws-protocol) under its earlier name. The SDK has no setting for it, so this front listens on the live
view's address, and for each connection:

- reads the client's HTTP upgrade request; when it offers `foxglove.websocket.v1` and not `foxglove.sdk.v1`, offers
  `foxglove.sdk.v1` to the SDK's server (on a loopback port of its own) in its place, and names the client's
  subprotocol in the server's 101 answer (a client checks that it gets the one it offered);
- leaves every other request as it is (the SDK answers it, 400 included);
- then passes the bytes through both ways untouched, until either side closes.
"""
from __future__ import annotations

import contextlib
import re
import socket
import threading

SDK_SUBPROTOCOL = "foxglove.sdk.v1"
LEGACY_SUBPROTOCOL = "foxglove.websocket.v1"
MAX_HEAD_BYTES = 64 * 1024
_PROTOCOL_HEADER = re.compile(rb"^(sec-websocket-protocol[ \t]*:)([^\r\n]*)", re.IGNORECASE | re.MULTILINE)


def offered_subprotocols(head: bytes) -> list[str]:
    """The subprotocols a request head offers (every Sec-WebSocket-Protocol header, comma-separated values)."""
    return [value.strip() for match in _PROTOCOL_HEADER.finditer(head)
            for value in match.group(2).decode("latin-1").split(",") if value.strip()]


def rewrite_request(head: bytes) -> tuple[bytes, bool]:
    """(head for the SDK, whether the answer must name the legacy subprotocol)."""
    offered = offered_subprotocols(head)
    if SDK_SUBPROTOCOL in offered or LEGACY_SUBPROTOCOL not in offered:
        return head, False
    lines, replaced = [], False
    for line in head.split(b"\r\n"):
        match = _PROTOCOL_HEADER.match(line)
        if match is None:
            lines.append(line)
        elif not replaced:  # one header is enough; the others offered nothing the SDK accepts
            lines.append(match.group(1) + b" " + SDK_SUBPROTOCOL.encode())
            replaced = True
    return b"\r\n".join(lines), True


def rewrite_response(head: bytes) -> bytes:
    """The SDK's answer with the legacy subprotocol named where it names its own."""
    return _PROTOCOL_HEADER.sub(lambda m: m.group(1) + b" " + LEGACY_SUBPROTOCOL.encode(), head)


def _read_head(sock: socket.socket) -> tuple[bytes, bytes]:
    """(HTTP head including its blank line, bytes after it); what was read when the peer closed early."""
    data = b""
    while b"\r\n\r\n" not in data and len(data) < MAX_HEAD_BYTES:
        chunk = sock.recv(4096)
        if not chunk:
            return data, b""
        data += chunk
    head, sep, rest = data.partition(b"\r\n\r\n")
    return head + sep, rest


def _pipe(source: socket.socket, sink: socket.socket) -> None:
    try:
        while chunk := source.recv(65536):
            sink.sendall(chunk)
    except OSError:
        pass
    finally:
        with contextlib.suppress(OSError):
            sink.shutdown(socket.SHUT_WR)


class SubprotocolFront:
    """Listens on host:port (0: any free port; the bound one is ``port``) and serves every connection through the
    SDK server at 127.0.0.1:``backend_port``. ``close()`` stops listening and ends the open connections."""

    def __init__(self, host: str, port: int, backend_port: int) -> None:
        self.backend = ("127.0.0.1", backend_port)
        self.listener = socket.create_server((host, port), reuse_port=False)
        self.port = self.listener.getsockname()[1]
        self._open: set[socket.socket] = set()
        self._lock = threading.Lock()
        self._closed = False
        threading.Thread(target=self._accept, name="live-view-front", daemon=True).start()

    def _accept(self) -> None:
        while True:
            try:
                client, _ = self.listener.accept()
            except OSError:
                return  # closed
            threading.Thread(target=self._serve, args=(client,), name="live-view-front-conn", daemon=True).start()

    def _track(self, *socks: socket.socket) -> bool:
        with self._lock:
            if self._closed:
                return False
            self._open.update(socks)
            return True

    def _serve(self, client: socket.socket) -> None:
        server = None
        try:
            client.setsockopt(socket.IPPROTO_TCP, socket.TCP_NODELAY, 1)
            head, rest = _read_head(client)
            if not head:
                return
            head, legacy = rewrite_request(head)
            server = socket.create_connection(self.backend)
            server.setsockopt(socket.IPPROTO_TCP, socket.TCP_NODELAY, 1)
            if not self._track(client, server):
                return
            server.sendall(head + rest)
            answer, after = _read_head(server)
            client.sendall((rewrite_response(answer) if legacy else answer) + after)
            upstream = threading.Thread(target=_pipe, args=(client, server), daemon=True)
            upstream.start()
            _pipe(server, client)
            upstream.join()
        except OSError:
            pass
        finally:
            with self._lock:
                self._open.discard(client)
                self._open.discard(server)
            for sock in (client, server):
                if sock is not None:
                    sock.close()

    def close(self) -> None:
        with self._lock:
            self._closed = True
            socks = list(self._open)
        self.listener.close()
        for sock in socks:
            with contextlib.suppress(OSError):
                sock.shutdown(socket.SHUT_RDWR)
