"""The live view's rclpy node: the loop's display mirrors -> Foxglove channels, read only while a client watches.

The live view never reads a loop topic: DDS would deliver every sample of it to this process, at the loop's
expense (benchmarks/bench_live_view.py measured 14-31 % of the loop's rate for six topics on 2 cores). The loop
nodes decimate at the source instead (hdd_common.display): at most ``display_rate`` times a second they also
publish a sample's loop messages, the same CDR bytes, on /hdd/_display/<name>, and only while a reader of that
mirror is matched. This node reads a mirror only while some WebSocket client subscribes to its channel (or, for
/hdd/controller_state, to the plot page's channel), so with nobody watching the loop pays nothing. Its readers are
best effort (a display never holds the loop back); their node is spun by no executor, and a timer takes what
arrived POLL_PERIOD_S apart, so Python handles the display rate's messages, in batches. The bytes are forwarded
untouched, stamped with their simulated time; the server's time (Capability.Time) is the newest stamp forwarded
(simulated time, as foxglove_bridge gives with use_sim_time). /parameter_events is forwarded to clients that
subscribed to parameter updates. Clients offering either WebSocket subprotocol, `foxglove.sdk.v1` or
`foxglove.websocket.v1`, are served (subprotocols.py).
"""
from __future__ import annotations

import json
import threading
from collections.abc import Callable

import foxglove
from foxglove.websocket import Capability, ChannelView, Client
from rcl_interfaces.msg import ParameterEvent
from rclpy.node import Node
from rclpy.qos import HistoryPolicy, QoSProfile, ReliabilityPolicy
from rclpy.task import Future

from hdd_common import topics
from hdd_common.display import display_topic
from hdd_tools.rostools.live_view.channels import PLOT_SCHEMA, PLOT_TOPIC, LOOP_TYPES, loop_channel_specs
from hdd_tools.rostools.live_view.decimation import PlotBatch, stamp_and_sample
from hdd_tools.rostools.live_view.parameters import ParameterBridge, to_foxglove
from hdd_tools.rostools.live_view.subprotocols import SubprotocolFront

NODE_NAME = "live_view"
PLOT_PERIOD_S = 0.05  # the plot page gets a batch 20 times a second
SYNC_PERIOD_S = 0.05  # how soon a client's (un)subscribe reaches the ROS subscriptions
POLL_PERIOD_S = 0.02  # how often the mirrors' readers are emptied
# Best effort, like the mirrors' writers; deep enough for what display_rate (at most 1000 Hz) brings in a poll.
LIVE_QOS = QoSProfile(depth=64, history=HistoryPolicy.KEEP_LAST, reliability=ReliabilityPolicy.BEST_EFFORT)


def _never_called(_data: bytes) -> None:
    """Callback of the polled readers (their node is in no executor)."""


def _msg_class(type_name: str) -> type:
    package, _, name = type_name.partition("/msg/")
    return getattr(__import__(f"{package}.msg", fromlist=[name]), name)


class _Listener(foxglove.websocket.ServerListener):
    """The WebSocket server's callbacks (run on the server's threads): bookkeeping and parameter calls only."""

    def __init__(self, live: LiveViewNode) -> None:
        self.live = live

    def on_subscribe(self, client: Client, channel: ChannelView) -> None:
        self.live.watch(channel.topic, +1)

    def on_unsubscribe(self, client: Client, channel: ChannelView) -> None:
        self.live.watch(channel.topic, -1)

    def on_get_parameters(self, client: Client, param_names: list[str], request_id: str | None = None) -> list:
        return self.live.parameters.get(param_names)

    def on_set_parameters(self, client: Client, parameters: list, request_id: str | None = None) -> list:
        return self.live.parameters.set(parameters)


class LiveViewNode(Node):
    """Streams the loop to Foxglove WebSocket clients; ``done`` never completes by itself (runs until a signal)."""

    executor_kind = "events"

    def __init__(self, host: str = "127.0.0.1", port: int = 8765, topic_names: list[str] | None = None,
                 on_ready: Callable[[LiveViewNode], None] | None = None, **node_kwargs) -> None:
        super().__init__(NODE_NAME, **node_kwargs)
        self.done = Future()
        self.closers: list[Callable[[], None]] = []  # run by close(), e.g. the plot page's server
        self.watchers: dict[str, int] = {}  # topic -> subscribed clients (channel subscriptions)
        self.watch_lock = threading.Lock()
        self.subscribed: dict[str, object] = {}  # loop topic -> ROS subscription of its display mirror
        self.forwarded = dict.fromkeys(LOOP_TYPES, 0)
        self.unreadable = 0
        self.plot = PlotBatch()
        self.latest_stamp_ns: int | None = None  # newest simulated time forwarded
        self.sent_stamp_ns: int | None = None
        self.fox_context = foxglove.Context()
        self.channels = {spec.topic: foxglove.Channel(
            spec.topic, schema=foxglove.Schema(name=spec.schema_name, encoding=spec.schema_encoding,
                                               data=spec.schema_text.encode()),
            message_encoding=spec.message_encoding, context=self.fox_context)
            for spec in loop_channel_specs(topic_names)}
        self.plot_channel = foxglove.Channel(PLOT_TOPIC, schema=PLOT_SCHEMA, context=self.fox_context)
        self.readers = Node(f"_{NODE_NAME}_readers", context=self.context, start_parameter_services=False,
                            enable_rosout=False)
        params_node = Node(f"_{NODE_NAME}_parameters", context=self.context, start_parameter_services=False,
                           enable_rosout=False)
        self.parameters = ParameterBridge(params_node, self.warn_clients, exclude={self.get_fully_qualified_name()})
        # The SDK's server on a loopback port of its own, behind a front on host:port that also takes clients of
        # the protocol's earlier name, foxglove.websocket.v1 (subprotocols.py).
        self.server = foxglove.start_server(
            name="hdd servo loop (live view)", host="127.0.0.1", port=0, context=self.fox_context,
            capabilities=[Capability.Parameters, Capability.Time], server_listener=_Listener(self))
        try:
            self.front = SubprotocolFront(host, port, self.server.port)
        except OSError as exc:
            self.server.stop()
            raise RuntimeError(str(exc)) from None
        self.port = self.front.port  # where clients connect
        self.create_subscription(ParameterEvent, "/parameter_events", self._on_parameter_event, 100)
        self.create_timer(SYNC_PERIOD_S, self._sync_subscriptions)
        self.create_timer(PLOT_PERIOD_S, self._flush)
        self.create_timer(POLL_PERIOD_S, self._poll)
        self.get_logger().info(f"Foxglove WebSocket server on ws://{host}:{self.port} "
                               f"({', '.join(self.channels)}, from their display mirrors)")
        if on_ready is not None:
            on_ready(self)

    # --- client bookkeeping (server threads) ---------------------------------------------------------------

    def watch(self, channel_topic: str, delta: int) -> None:
        topic = topics.CONTROLLER_STATE if channel_topic == PLOT_TOPIC else channel_topic
        with self.watch_lock:
            key = (channel_topic, topic)
            self.watchers[key] = max(self.watchers.get(key, 0) + delta, 0)

    def warn_clients(self, text: str) -> None:
        self.get_logger().warning(text)
        self.server.publish_status(text, foxglove.StatusLevel.Warning)

    # --- executor callbacks ------------------------------------------------------------------------------

    def _sync_subscriptions(self) -> None:
        with self.watch_lock:
            wanted = {topic for (_, topic), n in self.watchers.items() if n > 0}
        for topic in wanted - set(self.subscribed):
            mirror = display_topic(topic)
            if self.count_publishers(mirror) == 0:
                continue  # no loop node yet: retried at the next sync
            if topic in self.channels or topic == topics.CONTROLLER_STATE:
                # On the readers' node, which no executor spins: no callback per message, _poll takes them.
                self.subscribed[topic] = self.readers.create_subscription(
                    _msg_class(LOOP_TYPES[topic]), mirror, _never_called, LIVE_QOS, raw=True)
                self.get_logger().info(f"streaming {topic} (from {mirror})")
        for topic in list(self.subscribed):
            if topic in wanted and self.count_publishers(display_topic(topic)) > 0:
                continue
            # No client, or the run is over: the next run's nodes get the same start-up order as without us.
            self.readers.destroy_subscription(self.subscribed.pop(topic))
            why = "no client" if topic not in wanted else "no publisher"
            self.get_logger().info(f"stopped streaming {topic} ({why})")

    def _poll(self) -> None:
        """Forward what the mirrors brought since the last poll, in order (already decimated by the nodes)."""
        for topic, sub in self.subscribed.items():
            with sub.handle:
                while (taken := sub.handle.take_message(sub.msg_type, True)) is not None:
                    self._forward(topic, taken[0])

    def _forward(self, topic: str, data: bytes) -> None:
        try:
            t_ns = stamp_and_sample(data)[0]
        except ValueError:
            self.unreadable += 1
            return
        if self.latest_stamp_ns is None or t_ns > self.latest_stamp_ns:
            self.latest_stamp_ns = t_ns
        channel = self.channels.get(topic)
        if channel is not None:
            channel.log(data, log_time=t_ns)
            self.forwarded[topic] += 1
        if topic == topics.CONTROLLER_STATE:
            try:
                self.plot.add_controller_state(data)
            except ValueError:
                self.unreadable += 1

    def _flush(self) -> None:
        batch = self.plot.take()
        if batch is not None:
            self.plot_channel.log(json.dumps(batch).encode(),
                                  log_time=round(batch["t"][-1] * 1e9))
        if self.latest_stamp_ns is not None and self.latest_stamp_ns != self.sent_stamp_ns:
            self.sent_stamp_ns = self.latest_stamp_ns
            self.server.broadcast_time(self.latest_stamp_ns)

    def _on_parameter_event(self, event: ParameterEvent) -> None:
        if event.node == self.get_fully_qualified_name():
            return
        changed = [to_foxglove(event.node, p.name, p.value) for p in (*event.new_parameters, *event.changed_parameters)]
        if changed:
            self.server.publish_parameter_values(changed)

    def close(self) -> None:
        for closer in self.closers:
            closer()
        self.front.close()
        self.server.stop()
        self.parameters.close()
        self.parameters.node.destroy_node()
        self.readers.destroy_node()
