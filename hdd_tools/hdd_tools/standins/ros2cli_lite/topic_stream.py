"""`ros2 topic echo` and `ros2 topic hz`: subscribe on the CLI node and print until Ctrl-C (echo: or `--once`).

As ros2topic (Jazzy): the type comes from the graph (waiting, with one warning, until the topic is published), the
subscription QoS is --qos-profile (sensor_data) with reliability and durability adapted to the publishers unless
given (one deviation: a reliable subscription keeps all messages unless --qos-depth or --qos-history is given, so
that a reliable echo receives every message however slowly it prints); hz subscribes with sensor_data QoS (raw bytes unless --filter needs the message) and prints once per second
of receive time `average rate: R\\n\\tmin: ..s max: ..s std dev: ..s window: N`.
"""
from __future__ import annotations

import math
import sys
import threading
import time
from collections import deque

from hdd_tools.standins.ros2cli_lite.discovery import default_floor


def _message_class(type_name: str):
    from hdd_tools.standins.ros2cli_lite.param_api import CliError

    from hdd_tools.standins.action_topics import message_class

    parts = type_name.split("/")
    if len(parts) not in (2, 3) or not all(parts):
        raise CliError("The passed message type is invalid")
    try:
        return message_class(type_name)
    except (ImportError, AttributeError):
        raise CliError(f"The message type '{type_name}' is invalid") from None


def wait_for_type(cli, topic: str, spin_time: float | None) -> str:
    """The topic's type once it is in the graph (ros2topic's get_msg_class(blocking=True)); the warning only once
    discovery had `spin_time` to find it."""
    from hdd_tools.standins.ros2cli_lite.param_api import CliError

    warned = False
    while True:
        types = dict(cli.node.get_topic_names_and_types()).get(topic)
        if types:
            if len(types) > 1:
                raise CliError(f"Cannot echo topic '{topic}', as it contains more than one type: "
                               f"[{', '.join(types)}]")
            return types[0]
        if not warned and time.monotonic() - cli.started >= (default_floor() if spin_time is None else spin_time):
            print(f"WARNING: topic [{topic}] does not appear to be published yet", file=sys.stderr)
            warned = True
        time.sleep(0.02)


def choose_qos(node, args):  # rclpy Node, QoSProfile
    """ros2topic's choose_qos: the preset profile, reliability/durability matched to the publishers if not given."""
    from rclpy.qos import (DurabilityPolicy, HistoryPolicy, QoSPresetProfiles, QoSProfile, ReliabilityPolicy)

    base = QoSPresetProfiles.get_from_short_key(args.qos_profile)
    qos = QoSProfile(history=base.history, depth=base.depth, reliability=base.reliability,
                     durability=base.durability)
    publishers = node.get_publishers_info_by_topic(args.topic_name)
    if args.qos_reliability is None and publishers:
        reliable = all(p.qos_profile.reliability == ReliabilityPolicy.RELIABLE for p in publishers)
        qos.reliability = ReliabilityPolicy.RELIABLE if reliable else ReliabilityPolicy.BEST_EFFORT
    elif args.qos_reliability is not None:
        qos.reliability = ReliabilityPolicy.get_from_short_key(args.qos_reliability)
    if args.qos_durability is None and publishers:
        transient = all(p.qos_profile.durability == DurabilityPolicy.TRANSIENT_LOCAL for p in publishers)
        qos.durability = DurabilityPolicy.TRANSIENT_LOCAL if transient else DurabilityPolicy.VOLATILE
    elif args.qos_durability is not None:
        qos.durability = DurabilityPolicy.get_from_short_key(args.qos_durability)
    if args.qos_history is not None:
        qos.history = HistoryPolicy.get_from_short_key(args.qos_history)
    elif qos.reliability == ReliabilityPolicy.RELIABLE and args.qos_depth < 0:
        # The preset's history of 5 drops what a slow printer has not taken yet, reliable or not (echo got 332 of
        # a 600-message bag played at rate 0.1): a reliable echo keeps every message unless given a depth.
        qos.history = HistoryPolicy.KEEP_ALL
    if args.qos_depth >= 0:
        qos.depth = args.qos_depth
    return qos


def verb_echo(cli, args) -> int:
    from hdd_tools.standins.ros2cli_lite.message_text import message_to_csv, message_to_yaml
    from hdd_tools.standins.ros2cli_lite.param_api import CliError

    node = cli.node
    if not args.topic_name.startswith("/"):
        args.topic_name = "/" + args.topic_name
    msg_class = _message_class(args.message_type or wait_for_type(cli, args.topic_name, args.spin_time))
    fields = args.field.split(".") if args.field else []
    truncate = None if args.full_length else args.truncate_length
    done = threading.Event()
    failed: list[str] = []
    lock = threading.Lock()

    def on_message(msg) -> None:
        if done.is_set():
            return
        value = msg
        for name in fields:
            try:
                value = getattr(value, name)
            except AttributeError:
                failed.append(f"Invalid field value '{args.field}'")
                done.set()
                return
        text = message_to_csv(value, truncate) if args.csv else message_to_yaml(value, truncate, args.flow_style)
        with lock:
            sys.stdout.write(text if args.csv else text + "---")
            sys.stdout.write("\n")
            sys.stdout.flush()
        if args.once:
            done.set()

    node.create_subscription(msg_class, args.topic_name, on_message, choose_qos(node, args))
    while not done.wait(0.2):
        pass
    if failed:
        raise CliError(failed[0])
    return 0


class RateMeter:
    """Intervals between received messages (ns), the last `window` of them; one report per second of stamps."""

    def __init__(self, window: int) -> None:
        self.intervals: deque[int] = deque(maxlen=window)
        self.last_ns = -1
        self.printed_ns = 0
        self.lock = threading.Lock()

    def add(self, now_ns: int) -> None:
        with self.lock:
            if self.last_ns < 0 or now_ns < self.last_ns:  # first message, or time went back: start again
                self.intervals.clear()
            else:
                self.intervals.append(now_ns - self.last_ns)
            self.last_ns = now_ns

    def report(self) -> str | None:
        """ros2topic hz's line, at most once per second of receive time (None until there is something new)."""
        with self.lock:
            if not self.intervals:
                return None
            if self.printed_ns == 0:
                self.printed_ns = self.last_ns
                return None
            if self.last_ns < self.printed_ns + 1_000_000_000:
                return None
            times = list(self.intervals)
            self.printed_ns = self.last_ns
        n = len(times)
        mean = sum(times) / n
        rate = 1e9 / mean if mean > 0 else 0.0
        std = math.sqrt(sum((x - mean) ** 2 for x in times) / n)
        return (f"average rate: {rate:.3f}\n\tmin: {min(times) * 1e-9:.3f}s max: {max(times) * 1e-9:.3f}s "
                f"std dev: {std * 1e-9:.5f}s window: {n}")


def verb_hz(cli, args) -> int:
    from rclpy.clock import Clock, ClockType
    from rclpy.qos import qos_profile_sensor_data

    from hdd_tools.standins.ros2cli_lite.param_api import CliError

    node = cli.node
    check = None
    if args.filter_expr:  # checked before waiting for the topic
        try:
            code = compile(args.filter_expr, "<filter>", "eval")
        except SyntaxError as exc:
            raise CliError(f"Invalid filter expression '{args.filter_expr}': {exc.msg}") from None
        check = lambda m: eval(code, {}, {"m": m})  # noqa: E731 - ros2topic's --filter is a Python expression
    if not args.topic_name.startswith("/"):
        args.topic_name = "/" + args.topic_name
    msg_class = _message_class(wait_for_type(cli, args.topic_name, args.spin_time))
    clock = Clock(clock_type=ClockType.SYSTEM_TIME) if args.use_wtime else node.get_clock()
    meter = RateMeter(args.window_size)

    def on_message(msg) -> None:
        if check is not None and not check(msg):
            return
        meter.add(clock.now().nanoseconds)

    node.create_subscription(msg_class, args.topic_name, on_message, qos_profile_sensor_data, raw=check is None)
    while True:
        time.sleep(0.1)
        line = meter.report()
        if line is not None:
            print(line, flush=True)
