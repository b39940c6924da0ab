"""`ros2 run hdd_tools live_view`: stream a running loop to Foxglove (WebSocket) and to a plot page in a browser.

    ros2 run hdd_tools live_view                       # ws://127.0.0.1:8765, page http://127.0.0.1:8080/
    ros2 run hdd_tools live_view --host 0.0.0.0 --http-port -1   # all interfaces, no page

In Foxglove: Open connection -> Foxglove WebSocket -> ws://<host>:8765. In PlotJuggler 4: the Foxglove WebSocket
streamer, same address; Lichtblick and other clients of either subprotocol (foxglove.sdk.v1, foxglove.websocket.v1)
connect there too. The data come from the loop nodes' display mirrors /hdd/_display/*, at their display_rate
parameter (50 Hz by default; e.g. ros2 param set /hdd_controller display_rate 200). Exit codes: 0 stopped by
SIGINT/SIGTERM, 2 bad arguments or a port in use.
"""
from __future__ import annotations

import argparse
import sys

from hdd_common.node_cli import split_ros_args
from hdd_common.ros.ros_runtime import StartupError, run_node
from hdd_tools.rostools.live_view.channels import LOOP_TYPES


def _port(text: str, allow_off: bool = True) -> int:
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"not a port number: {text!r}") from None
    if not (-1 if allow_off else 0) <= value <= 65535:
        off = ", -1: off" if allow_off else ""
        raise argparse.ArgumentTypeError(f"must be a port 0-65535 (0: any free one{off}), got {value}")
    return value


def _ws_port(text: str) -> int:
    return _port(text, allow_off=False)


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="ros2 run hdd_tools live_view", description=__doc__.split("\n\n")[0],
                                     epilog=__doc__.split("\n\n", 1)[1], formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--host", default="127.0.0.1", help="address to listen on (%(default)s; 0.0.0.0: all)")
    parser.add_argument("--port", type=_ws_port, default=8765, help="Foxglove WebSocket port (%(default)s; 0: any free)")
    parser.add_argument("--http-port", type=_port, default=8080,
                        help="port of the plot page (%(default)s; 0: any free; -1: no page)")
    parser.add_argument("--topics", nargs="+", choices=list(LOOP_TYPES), metavar="TOPIC",
                        help=f"topics to offer (default all: {' '.join(LOOP_TYPES)})")
    return parser


def main(argv: list[str] | None = None) -> int:
    argv, ros_args = split_ros_args(sys.argv[1:] if argv is None else argv)
    args = build_parser().parse_args(argv)

    def factory():  # a LiveViewNode (rclpy imported only once the arguments are good)
        from hdd_tools.rostools.live_view.node import LiveViewNode
        from hdd_tools.rostools.live_view.web import WebAssetsMissing, start_web_server

        try:
            node = LiveViewNode(args.host, args.port, args.topics)
        except RuntimeError as exc:  # foxglove's server could not bind
            raise StartupError(f"cannot start the Foxglove WebSocket server on {args.host}:{args.port}: {exc}") from None
        page = ""
        if args.http_port >= 0:
            try:
                web = start_web_server(args.host, args.http_port, node.port)
            except (WebAssetsMissing, OSError) as exc:
                node.close()
                node.destroy_node()
                raise StartupError(f"plot page on {args.host}:{args.http_port}: {exc}") from None
            node.closers.append(web.shutdown)
            page = f", plot page http://{args.host}:{web.server_address[1]}/"
        print(f"live view ready: Foxglove WebSocket ws://{args.host}:{node.port}{page}", flush=True)
        return node

    return run_node("live_view", factory, ["live_view", *ros_args], exit_process=True)


if __name__ == "__main__":
    sys.exit(main())
