"""Player: `ros2 bag play` for machines without rosbag2, replaying our MCAP bags (hdd_tools.bag, no rosbag2_py).

Follows ros2bag's `play` verb (Jazzy): node `rosbag2_player`, the recorded serialized (CDR) messages published raw
in log-time order, spaced by their log-time differences divided by `--rate`; QoS rebuilt from the recorded
`offered_qos_profiles` like rosbag2 (keep-last with the recorded depth, or UNKNOWN_DEPTH when the depth is 0/unknown as
Fast-DDS reports for remote publishers; the recorded reliability and durability, best effort / volatile when the
recorded publishers disagree).

Differences from rosbag2, all documented in `--help`:
- no std_srvs / rosbag2_interfaces here, so no `~/pause`, `~/resume`, ... services. Pause/resume: SPACE on a
  terminal (also CURSOR_RIGHT play next, CURSOR_UP/DOWN rate +-10%), or `kill -USR1 <pid>` toggles pause from
  anywhere (the way to resume a `--start-paused` player whose stdin is not a terminal);
- before the first message it waits as long as discovery needs (rosbag2 publishes at once, and a `record -a` or
  `topic echo` started just before it then misses the first messages): until discovery settled
  (ros2cli_lite/discovery.py: at least one participant announcement period, 3.5 s with localhost discovery; a
  subscriber that subscribes once it sees our publishers, as `record -a` and `topic echo` do, is on the graph by
  then), then until the played topics' subscriptions on the graph are matched (at most 5 s);
  `--wait-for-subscribers TIMEOUT` (extension) waits instead until every played topic has a matched subscription, at
  most TIMEOUT, 0 does not wait. rosbag2's `--delay` (sleep before each loop) exists here too;
- after the last message it waits (up to 10 s, or `--wait-for-all-acked` ms) until reliable subscribers
  acknowledged everything, so that a short playback is not cut off by the process exit (Fast-DDS repairs a lost
  sample only after a heartbeat, every 3 s);
- `--read-ahead-queue-size`, `--disable-loan-message`, `--storage-config-file` are accepted and ignored (the bag is
  read into memory at start); only the `mcap` storage exists.

Exit codes: 0 done (or stopped by SIGINT/SIGTERM), 1 bad input (one line on stderr), 2 bad arguments (argparse) or
a truncated bag (what was read is played, and a warning says so).
"""
from __future__ import annotations

import argparse
import os
import re
import select
import signal
import sys
import threading
import time
from dataclasses import dataclass, field
from typing import Any, Sequence

from hdd_common.node_cli import split_ros_args
from hdd_tools.standins.action_topics import message_class
from hdd_tools.standins.ros2cli_lite.discovery import POLL_S, DiscoverySettle, snapshot

PROG = "ros2 bag play"
MATCH_WAIT_S = 5.0  # discovery settled: how long the subscriptions on the graph may take to match our publishers
READER_MATCH_S = 0.25  # our writer matched a reader: let the reader side match our writer too
DEFAULT_ACK_WAIT_S = 10.0
# Playback depth when the recorded one is 0/unknown (Fast-DDS reports remote publishers so). rosbag2 takes 10; a
# reliable keep-last writer drops what its history cannot hold until acknowledged, and a simulated-time bag played
# at rate 2 sends thousands of messages per second (10 lost ~7 % of a 2000-sample loop bag to a recorder here).
UNKNOWN_DEPTH = 10000
_INFINITE = (9223372036, 854775807)


def _number(kind: type, positive: bool):  # an argparse type converter
    """An argparse `type=`: text -> kind (int or float), refused with rosbag2's message when below the bound
    (positive: > 0, else >= 0)."""

    def convert(text: str):
        try:
            value = kind(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"invalid {kind.__name__} value: {text!r}") from None
        if value != value:  # NaN passes neither bound, but is not below either
            raise argparse.ArgumentTypeError(f"Value {text!r} is not a number.")
        if not (value > 0 if positive else value >= 0):
            bound = "less than or equal to zero" if positive else "less than zero"
            raise argparse.ArgumentTypeError(f"Value {value} is {bound}.")
        return value

    return convert


_positive_float = _number(float, positive=True)
_not_negative_float = _number(float, positive=False)
_not_negative_int = _number(int, positive=False)


def build_parser(prog: str = PROG) -> argparse.ArgumentParser:
    """The options of rosbag2 Jazzy's `ros2 bag play` that make sense here, plus `--wait-for-subscribers`."""
    p = argparse.ArgumentParser(
        prog=prog,
        description="Play back ROS data from a bag.",
        epilog="Keyboard controls (stdin a terminal): SPACE pause/resume, CURSOR_RIGHT play next message (paused), "
        "CURSOR_UP/CURSOR_DOWN rate +/-10%. No pause/resume services here (no std_srvs): `kill -USR1 <pid>` "
        "toggles pause, e.g. to resume a --start-paused player without a terminal. Exit: 0 done or stopped by "
        "SIGINT/SIGTERM, 1 bad input, 2 bad arguments or truncated bag (played up to its last complete chunk).",
    )
    p.add_argument("bag_path", help="Bag to open (a bag directory or an .mcap file).")
    p.add_argument("-s", "--storage", default="", choices=["mcap"],
                   help="Storage implementation of bag. By default tries to determine from metadata (only mcap).")
    p.add_argument("--read-ahead-queue-size", type=int, default=1000,
                   help="Accepted for compatibility and ignored: the whole bag is read into memory at start.")
    p.add_argument("-r", "--rate", type=_positive_float, default=1.0,
                   help="rate at which to play back messages. Valid range > 0.0.")
    p.add_argument("--topics", type=str, default=[], metavar="topic", nargs="+",
                   help="Space-delimited list of topics to play.")
    p.add_argument("-e", "--regex", default="",
                   help="Play only topics matching this regular expression (whole name, like rosbag2).")
    p.add_argument("-x", "--exclude-regex", default="",
                   help="Regular expression (whole name) of topics not to play.")
    p.add_argument("--exclude-topics", type=str, default=[], metavar="topic", nargs="+",
                   help="Space-delimited list of topics not to play.")
    p.add_argument("--qos-profile-overrides-path", metavar="FILE",
                   help="Path to a yaml file defining overrides of the QoS profile for specific topics "
                   "(topic: {history, depth, reliability, durability, deadline, lifespan, liveliness, ...}).")
    p.add_argument("-l", "--loop", action="store_true",
                   help="enables loop playback when playing a bagfile: it starts back at the beginning on "
                   "reaching the end and plays indefinitely.")
    p.add_argument("--remap", "-m", default=[], nargs="+", metavar="old:=new",
                   help='list of topics to be remapped: in the form "old_topic1:=new_topic1 '
                   'old_topic2:=new_topic2 etc."')
    p.add_argument("--storage-config-file", help="Accepted for compatibility and ignored.")
    p.add_argument("--clock", type=_positive_float, nargs="?", const=40, default=0, metavar="HZ",
                   help="Publish to /clock at a specific frequency in Hz, to act as a ROS Time Source. Value must "
                   "be positive (bare flag: 40 Hz). Defaults to not publishing. If specified, /clock topic in "
                   "the bag file is excluded to publish.")
    p.add_argument("-d", "--delay", type=_not_negative_float, default=0.0,
                   help="Sleep duration before play (each loop), in seconds. Negative durations invalid.")
    p.add_argument("--playback-duration", type=float, default=-1.0,
                   help="Playback duration (bag time), in seconds. Negative durations mark an infinite playback. "
                   "Default is %(default)s.")
    until = p.add_mutually_exclusive_group()
    until.add_argument("--playback-until-sec", type=float, default=-1.0,
                       help="Playback until timestamp, expressed in seconds since epoch. A negative value "
                       "disables this feature.")
    until.add_argument("--playback-until-nsec", type=int, default=-1,
                       help="Playback until timestamp, expressed in nanoseconds since epoch. A negative value "
                       "disables this feature.")
    p.add_argument("--disable-keyboard-controls", action="store_true",
                   help="disables keyboard controls for playback")
    p.add_argument("-p", "--start-paused", action="store_true", default=False,
                   help="Start the playback player in a paused state (resume: SPACE, or kill -USR1 <pid>).")
    p.add_argument("--start-offset", type=_not_negative_float, default=0.0,
                   help="Start the playback player this many seconds into the bag file.")
    p.add_argument("--wait-for-all-acked", type=_not_negative_int, default=-1, metavar="TIMEOUT",
                   help="Wait until all published messages are acknowledged by all subscribers or until the "
                   "timeout elapses in millisecond before play is terminated. 0 means wait forever. Valid only "
                   "for RELIABLE publishers. Default: wait at most 10 s.")
    p.add_argument("--wait-for-subscribers", type=_not_negative_float, default=None, metavar="TIMEOUT",
                   help="(hdd_tools extension) Before playing, wait up to TIMEOUT seconds until every played "
                   "topic has a matched subscription; 0: no wait. Default: until discovery settled (at least one "
                   "participant announcement period, 3.5 s), then until the subscriptions on the graph are matched "
                   "(at most 5 s).")
    p.add_argument("--disable-loan-message", action="store_true", help="Accepted for compatibility; no effect.")
    p.add_argument("--message-order", default="received", choices=["received", "sent"],
                   help="The reference to use for bag message chronological ordering. Choices: reception "
                   "timestamp, publication timestamp. Default: reception timestamp.")
    p.add_argument("--log-level", type=str, default=None, choices=["debug", "info", "warn", "error", "fatal"],
                   help="Logging level of the player node (default: info, or what --ros-args --log-level says).")
    return p


def _error(text: str) -> int:
    print(f"{PROG}: error: {text}", file=sys.stderr)
    return 1


def _warn(text: str) -> None:
    print(f"{PROG}: warning: {text}", file=sys.stderr)


# ---------------------------------------------------------------- QoS


def _duration(value: Any):  # rclpy Duration or None for "infinite"/absent
    from rclpy.duration import Duration

    if not isinstance(value, dict):
        return None
    sec, nsec = int(value.get("sec", 0)), int(value.get("nsec", 0))
    if (sec, nsec) == _INFINITE or (sec, nsec) == (0, 0):
        return None
    return Duration(seconds=sec, nanoseconds=nsec)


def qos_from_dict(d: dict[str, Any]):  # rclpy.qos.QoSProfile
    """A QoSProfile from a rosbag2-style map (v9 strings or v8 integers); missing keys keep rclpy's defaults."""
    from rclpy.qos import DurabilityPolicy, HistoryPolicy, LivelinessPolicy, QoSProfile, ReliabilityPolicy

    from hdd_tools.bag.metadata import normalize_qos

    n = normalize_qos(d)
    kwargs: dict[str, Any] = {}
    for key, policy in (("history", HistoryPolicy), ("reliability", ReliabilityPolicy),
                        ("durability", DurabilityPolicy), ("liveliness", LivelinessPolicy)):
        value = str(n[key]).lower()
        if value in ("unknown", "best_available"):
            continue
        try:
            kwargs[key] = policy.get_from_short_key(value)
        except KeyError:
            raise ValueError(f"invalid {key} {n[key]!r}") from None
    depth = int(n.get("depth") or 0)
    if kwargs.get("history") != HistoryPolicy.KEEP_ALL:
        kwargs["history"] = HistoryPolicy.KEEP_LAST
        kwargs["depth"] = depth if depth > 0 else UNKNOWN_DEPTH
    for key in ("deadline", "lifespan", "liveliness_lease_duration"):
        dur = _duration(n.get(key))
        if dur is not None:
            kwargs[key] = dur
    kwargs["avoid_ros_namespace_conventions"] = bool(n.get("avoid_ros_namespace_conventions", False))
    return QoSProfile(**kwargs)


def adapt_offered_qos(profiles: list[dict[str, Any]], topic: str = "") -> tuple[Any, list[str]]:
    """The playback QoS for a topic's recorded offers, like rosbag2's adapt_offer_to_recorded_offers.

    keep_last with the largest recorded depth (10 when 0/unknown), keep_all only when every offer was keep_all;
    reliable / transient_local only when every offer agrees (else best effort / volatile, with a warning)."""
    from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

    warnings: list[str] = []
    if not profiles:
        return QoSProfile(depth=UNKNOWN_DEPTH), warnings
    rel = {str(p.get("reliability", "reliable")).lower() for p in profiles}
    dur = {str(p.get("durability", "volatile")).lower() for p in profiles}
    hist = {str(p.get("history", "keep_last")).lower() for p in profiles}
    depth = max([int(p.get("depth") or 0) for p in profiles] + [0]) or UNKNOWN_DEPTH
    unset = ("system_default", "unknown", "best_available")
    rel = {"reliable" if r in unset else r for r in rel}
    dur = {"volatile" if r in unset else r for r in dur}

    def agreed(offers: set[str], strict: str, strict_policy: Any, loose: str, loose_policy: Any, what: str) -> Any:
        """The strict policy only when every offer asks for it; else the loose one (a warning when they mix)."""
        if offers == {strict}:
            return strict_policy
        if len(offers) > 1:
            warnings.append(f"{topic}: recorded publishers mix {what} policies; playing {loose}")
        return loose_policy

    reliability = agreed(rel, "reliable", ReliabilityPolicy.RELIABLE, "best effort", ReliabilityPolicy.BEST_EFFORT,
                         "reliability")
    durability = agreed(dur, "transient_local", DurabilityPolicy.TRANSIENT_LOCAL, "volatile",
                        DurabilityPolicy.VOLATILE, "durability")
    if hist == {"keep_all"}:
        qos = QoSProfile(history=HistoryPolicy.KEEP_ALL)
    else:
        qos = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=depth)
    qos.reliability = reliability
    qos.durability = durability
    return qos, warnings


def load_qos_overrides(path: str) -> dict[str, Any]:
    """topic -> QoSProfile from a rosbag2 QoS override file; ValueError (one line) on bad content."""
    import yaml

    try:
        with open(path, encoding="utf-8") as f:
            doc = yaml.safe_load(f) or {}
    except OSError as exc:
        raise ValueError(f"cannot read QoS overrides {path}: {exc.strerror}") from None
    except yaml.YAMLError:
        raise ValueError(f"QoS overrides file is not valid YAML: {path}") from None
    if not isinstance(doc, dict) or not all(isinstance(v, dict) for v in doc.values()):
        raise ValueError(f"QoS overrides must map topic names to QoS maps: {path}")
    return {str(topic): qos_from_dict(profile) for topic, profile in doc.items()}


# ---------------------------------------------------------------- playback clock and controls


@dataclass
class PlaybackClock:
    """Bag time as a function of wall (monotonic) time: anchored, scaled by the rate, frozen while paused."""

    rate: float
    paused: bool = False
    _anchor_bag: int = 0
    _anchor_wall: float = field(default_factory=time.monotonic)

    def jump(self, bag_ns: int) -> None:
        self._anchor_bag, self._anchor_wall = bag_ns, time.monotonic()

    def now(self) -> int:
        if self.paused:
            return self._anchor_bag
        return self._anchor_bag + int((time.monotonic() - self._anchor_wall) * self.rate * 1e9)

    def set_paused(self, paused: bool) -> None:
        self.jump(self.now())
        self.paused = paused

    def set_rate(self, rate: float) -> None:
        self.jump(self.now())
        self.rate = rate

    def wall_until(self, bag_ns: int) -> float:
        """Wall seconds until bag time reaches bag_ns (inf while paused)."""
        if self.paused:
            return float("inf")
        return (bag_ns - self.now()) / (self.rate * 1e9)


class Controls:
    """Requests from the keyboard thread and signal handlers, read by the playback loop."""

    def __init__(self) -> None:
        self.wake = threading.Event()
        self.stop = threading.Event()
        self._lock = threading.Lock()
        self._requests: list[str] = []

    def request(self, what: str) -> None:
        with self._lock:
            self._requests.append(what)
        self.wake.set()

    def take(self) -> list[str]:
        with self._lock:
            out, self._requests = self._requests, []
        return out

    def request_stop(self) -> None:
        self.stop.set()
        self.wake.set()


class Keyboard:
    """SPACE / arrow keys from a terminal stdin (cbreak mode, restored on stop)."""

    KEYS = {b" ": "toggle", b"\x1b[C": "next", b"\x1b[A": "faster", b"\x1b[B": "slower"}

    def __init__(self, controls: Controls) -> None:
        self.controls = controls
        self.fd = sys.stdin.fileno()
        self._old = None
        self._thread = threading.Thread(target=self._run, name="keyboard", daemon=True)
        self._done = threading.Event()

    @staticmethod
    def available() -> bool:
        try:
            fd = sys.stdin.fileno()
            return os.isatty(fd) and os.tcgetpgrp(fd) == os.getpgrp()  # foreground only (no SIGTTOU)
        except (OSError, ValueError, AttributeError):
            return False

    def start(self) -> None:
        import termios
        import tty

        self._old = termios.tcgetattr(self.fd)
        tty.setcbreak(self.fd)
        self._thread.start()

    def _run(self) -> None:
        while not self._done.is_set():
            ready, _, _ = select.select([self.fd], [], [], 0.2)
            if not ready:
                continue
            try:
                data = os.read(self.fd, 16)
            except OSError:
                return
            if not data:
                return
            while data:
                for key, what in self.KEYS.items():
                    if data.startswith(key):
                        self.controls.request(what)
                        data = data[len(key):]
                        break
                else:
                    data = data[1:]

    def stop(self) -> None:
        self._done.set()
        if self._old is not None:
            import termios

            termios.tcsetattr(self.fd, termios.TCSADRAIN, self._old)
            self._old = None


# ---------------------------------------------------------------- the player


def select_topics(bag: Any, args: argparse.Namespace) -> tuple[list[str], list[str]]:
    """(topics to play, warnings) after --topics, -e, -x, --exclude-topics and --clock."""
    warnings = []
    names = list(bag.topics)
    if args.topics:
        missing = [t for t in args.topics if t not in bag.topics]
        if missing:
            warnings.append("topic(s) not in the bag: " + " ".join(missing))
    include = re.compile(args.regex) if args.regex else None
    exclude = re.compile(args.exclude_regex) if args.exclude_regex else None
    excluded = set(args.exclude_topics) | ({"/clock"} if args.clock else set())
    out = []
    for name in names:
        if args.topics or include:
            if name not in args.topics and not (include and include.fullmatch(name)):
                continue
        if name in excluded or (exclude and exclude.fullmatch(name)):
            continue
        out.append(name)
    return out, warnings


class Player:
    """Publishes the selected messages of an opened bag from a `rosbag2_player` node."""

    def __init__(self, node: Any, bag: Any, topics: list[str], args: argparse.Namespace, controls: Controls,
                 qos_overrides: dict[str, Any], discovery_started: float | None = None) -> None:
        """``discovery_started``: when the node was created (monotonic), for the discovery wait."""
        self.node, self.bag, self.args, self.controls = node, bag, args, controls
        self.discovery_started = time.monotonic() if discovery_started is None else discovery_started
        self.log = node.get_logger()
        self.publishers: dict[str, Any] = {}
        for name in topics:
            info = bag.topics[name]
            try:
                cls = message_class(info.type)
            except (ImportError, AttributeError) as exc:
                self.log.warn(f"Ignoring a topic '{name}', reason: cannot load message type '{info.type}' ({exc}).")
                continue
            if name in qos_overrides:
                qos = qos_overrides[name]
            else:
                qos, notes = adapt_offered_qos(info.offered_qos_profiles, name)
                for note in notes:
                    self.log.warn(note)
            self.publishers[name] = node.create_publisher(cls, name, qos)
        self.clock_pub = None
        if args.clock:
            from rosgraph_msgs.msg import Clock

            self.clock_pub = node.create_publisher(Clock, "/clock", 10)
        offset_ns = int(args.start_offset * 1e9)
        self.messages = list(bag.messages(topics=list(self.publishers), start_offset_ns=offset_ns))
        if args.message_order == "sent":
            self.messages.sort(key=lambda m: m.publish_time)
        self._time = (lambda m: m.publish_time) if args.message_order == "sent" else (lambda m: m.log_time)
        self.base_ns = bag.start_ns + offset_ns
        if args.message_order == "sent" and self.messages:
            self.base_ns = min(self.base_ns, self.messages[0].publish_time)
        self.end_ns = None
        if args.playback_duration >= 0:
            self.end_ns = self.base_ns + int(args.playback_duration * 1e9)
        until = int(args.playback_until_sec * 1e9) if args.playback_until_sec >= 0 else args.playback_until_nsec
        if until >= 0:
            self.end_ns = until if self.end_ns is None else max(self.end_ns, until)
        self.clock = PlaybackClock(rate=args.rate, paused=args.start_paused)
        self.published = 0

    # -- waiting

    def wait_for_discovery(self) -> None:
        """Before the first message: the default waits until discovery settled (the subscribers on the graph known,
        including those that subscribe once they see our publishers, as `record -a` and `topic echo` do), then
        until each played topic's subscriptions on the graph are matched by our publisher (at most MATCH_WAIT_S).
        --wait-for-subscribers TIMEOUT: until every played topic has a matched subscription, at most TIMEOUT."""
        timeout = self.args.wait_for_subscribers
        if timeout is not None:
            self._wait_every_topic_matched(timeout)
            return
        rule = DiscoverySettle(self.discovery_started)
        while not self.controls.stop.is_set() and not rule.update(time.monotonic(), snapshot(self.node)):
            self.controls.stop.wait(POLL_S)
        deadline = time.monotonic() + MATCH_WAIT_S
        while not self.controls.stop.is_set():
            unmatched = [p.topic_name for p in self.publishers.values()
                         if p.get_subscription_count() < self.node.count_subscribers(p.topic_name)]
            if not unmatched:
                break
            if time.monotonic() >= deadline:
                self.log.warn(f"Subscribers on the graph not matched after {MATCH_WAIT_S:.0f} s on: "
                              + " ".join(unmatched))
                break
            self.controls.stop.wait(POLL_S)
        if any(p.get_subscription_count() for p in self.publishers.values()):
            self.controls.stop.wait(READER_MATCH_S)  # let the subscriber side match our writer too

    def _wait_every_topic_matched(self, timeout: float) -> None:
        deadline = time.monotonic() + timeout
        while not self.controls.stop.is_set():
            waiting = [p.topic_name for p in self.publishers.values() if p.get_subscription_count() == 0]
            if not waiting:
                self.controls.stop.wait(READER_MATCH_S)
                return
            if time.monotonic() >= deadline:
                if timeout:
                    self.log.warn("No subscriber after %.1f s on: %s" % (timeout, " ".join(waiting)))
                return
            self.controls.stop.wait(POLL_S)

    def wait_for_acks(self) -> None:
        from rclpy.duration import Duration
        from rclpy.qos import ReliabilityPolicy

        ms = self.args.wait_for_all_acked
        total = DEFAULT_ACK_WAIT_S if ms < 0 else (None if ms == 0 else ms / 1000)
        deadline = None if total is None else time.monotonic() + total
        for pub in self.publishers.values():
            if pub.qos_profile.reliability != ReliabilityPolicy.RELIABLE:
                continue
            while not self.controls.stop.is_set():
                left = 0.2 if deadline is None else min(0.2, deadline - time.monotonic())
                if left <= 0:
                    break
                if pub.wait_for_all_acked(Duration(seconds=left)):
                    break
                if deadline is not None and time.monotonic() >= deadline:
                    if ms >= 0:
                        self.log.warn(f"Timed out waiting for all published messages to be acknowledged on "
                                      f"{pub.topic_name}")
                    break

    # -- controls

    def _publish_clock(self, next_message_ns: int) -> None:
        """/clock at the playback time, never past the next message not yet played: a starved player (a busy
        machine) must not tell subscribers that a time has come whose messages they have not received."""
        from rosgraph_msgs.msg import Clock

        now = min(self.clock.now(), next_message_ns)
        msg = Clock()
        msg.clock.sec, msg.clock.nanosec = divmod(now, 1_000_000_000)
        self.clock_pub.publish(msg)

    def _handle_requests(self, next_index: int) -> int:
        """Apply pending control requests; returns how many messages to play next right now."""
        play_next = 0
        for what in self.controls.take():
            if what == "toggle":
                self.clock.set_paused(not self.clock.paused)
                self.log.info("Paused" if self.clock.paused else "Resuming playback.")
            elif what == "next":
                if self.clock.paused and next_index < len(self.messages):
                    play_next += 1
            elif what in ("faster", "slower"):
                rate = self.clock.rate * (1.1 if what == "faster" else 0.9)
                self.clock.set_rate(rate)
                self.log.info(f"Set rate to {rate:g}")
        return play_next

    # -- playback

    def play_once(self) -> bool:
        """One pass over the messages (after --delay); False when stopped."""
        if self.args.delay and self.controls.stop.wait(self.args.delay):
            return False
        self.clock.jump(self.base_ns)
        period = 1.0 / self.args.clock if self.args.clock else None
        next_tick = time.monotonic()
        i = 0
        while i < len(self.messages):
            if self.controls.stop.is_set():
                return False
            msg = self.messages[i]
            t = self._time(msg)
            if self.end_ns is not None and t > self.end_ns:
                break
            forced = self._handle_requests(i)
            if forced:
                for _ in range(forced):
                    if i >= len(self.messages):
                        break
                    m = self.messages[i]
                    self.clock.jump(self._time(m))
                    self._publish(m)
                    i += 1
                continue
            if period is not None and time.monotonic() >= next_tick:
                self._publish_clock(t)
                next_tick += period
                if next_tick < time.monotonic():
                    next_tick = time.monotonic() + period
            wait = self.clock.wall_until(t)
            if wait <= 0:
                self._publish(msg)
                i += 1
                continue
            if period is not None:
                wait = min(wait, max(0.0, next_tick - time.monotonic()))
            if wait == float("inf"):
                wait = 0.5
            if wait > 0:
                self.controls.wake.wait(wait)
                self.controls.wake.clear()
        return not self.controls.stop.is_set()

    def _publish(self, msg: Any) -> None:
        self.publishers[msg.topic].publish(msg.data)
        self.published += 1

    def run(self) -> None:
        self.wait_for_discovery()
        if self.clock.paused:
            self.log.info("Playback paused: press SPACE (terminal) or send SIGUSR1 "
                          f"(kill -USR1 {os.getpid()}) to resume.")
        while self.play_once() and self.args.loop and self.messages:
            pass
        self.wait_for_acks()


def main(argv: Sequence[str] | None = None) -> int:
    """`ros2 bag play BAG [options] [--ros-args ...]`; see the module docstring for exit codes."""
    ours, ros_args = split_ros_args(sys.argv[1:] if argv is None else argv)
    args = build_parser().parse_args(ours)
    for rule in args.remap:
        if ":=" not in rule:
            return _error(f"invalid remap rule {rule!r}: expected old_topic:=new_topic")
    for what, pattern in (("--regex", args.regex), ("--exclude-regex", args.exclude_regex)):
        try:
            re.compile(pattern)
        except re.error as exc:
            return _error(f"invalid {what} {pattern!r}: {exc}")

    from hdd_tools.bag import BagError, open_bag

    try:
        bag = open_bag(args.bag_path)
    except BagError as exc:
        return _error(str(exc))
    except OSError as exc:
        return _error(f"cannot read {args.bag_path}: {exc.strerror}")
    if bag.truncated:
        _warn(f"{bag.truncation_message}; playing what was read")
    topics, notes = select_topics(bag, args)
    for note in notes:
        _warn(note)
    try:
        overrides = load_qos_overrides(args.qos_profile_overrides_path) if args.qos_profile_overrides_path else {}
    except ValueError as exc:
        return _error(str(exc))

    import rclpy
    from rclpy.logging import LoggingSeverity
    from rclpy.signals import SignalHandlerOptions

    controls = Controls()
    try:
        rclpy.init(args=["ros2_bag_play", *ros_args], signal_handler_options=SignalHandlerOptions.NO)
    except Exception as exc:  # noqa: BLE001 - rcl refuses malformed --ros-args here
        detail = (str(exc).strip().splitlines() or [type(exc).__name__])[0]
        kind = "unknown ROS arguments" if "Unknown" in type(exc).__name__ else "invalid ROS arguments"
        return _error(f"{kind}: {detail}")
    previous = {}

    def on_stop(_signum: int, _frame: Any) -> None:
        controls.request_stop()

    for sig in (signal.SIGINT, signal.SIGTERM):
        previous[sig] = signal.signal(sig, on_stop)
    previous[signal.SIGUSR1] = signal.signal(signal.SIGUSR1, lambda *_: controls.request("toggle"))
    node = keyboard = None
    try:
        remaps = [x for rule in args.remap for x in ("--remap", rule)]
        started = time.monotonic()
        node = rclpy.create_node("rosbag2_player", cli_args=["--ros-args", *remaps] if remaps else None)
        if args.log_level:
            node.get_logger().set_level(getattr(LoggingSeverity, args.log_level.upper()))
        player = Player(node, bag, topics, args, controls, overrides, discovery_started=started)
        if not args.disable_keyboard_controls and Keyboard.available():
            keyboard = Keyboard(controls)
            keyboard.start()
            node.get_logger().info("Press SPACE for Pause/Resume, CURSOR_RIGHT for Play Next Message, "
                                   "CURSOR_UP/CURSOR_DOWN for Increase/Decrease Rate 10%")
        node.get_logger().info(
            f"Playing {args.bag_path}: {len(player.messages)} messages on {len(player.publishers)} topics "
            f"at rate {args.rate:g}")
        player.run()
        if not controls.stop.is_set():
            node.get_logger().info(f"Playback done: {player.published} messages published")
    except KeyboardInterrupt:
        pass
    finally:
        if keyboard is not None:
            keyboard.stop()
        if node is not None:
            node.destroy_node()
        rclpy.try_shutdown()
        for sig, handler in previous.items():
            signal.signal(sig, handler)
    return 2 if bag.truncated else 0  # the truncation was reported (one line) before playing


if __name__ == "__main__":
    sys.exit(main())
