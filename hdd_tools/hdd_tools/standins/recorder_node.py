"""Recorder: `ros2 bag record` for machines without rosbag2, writing rosbag2's MCAP layout.

It polls the graph, subscribes raw (serialized CDR, no deserialisation) to each requested topic once a publisher
shows its type, and appends what arrives to a BagWriter. Subscriptions with a deep history, reliable unless a
publisher is best effort (as rosbag2 adapts): nothing is dropped at the loop's rate. SIGINT/SIGTERM finalise the bag (summary, metadata.yaml). Which topics: as rosbag2 Jazzy decides (hidden ones,
e.g. an action's feedback and status, only with --include-hidden-topics; standins/action_topics.py).

A loop recording (`--expect-samples N`, as graph_runner and composed start it) leaves out the parameter
declarations on /parameter_events (events with new parameters only). A node declares its parameters in its
constructor, right after it creates its /parameter_events publisher, so whether the recorder hears them depends on
discovery timing (a multi-process recorder missed the controller's), and in one process on the executor's order
(the first /clock can come before them: an earlier rule, "only before the first /clock", let 10 of them through
in CI). That holds for a restarted controller too. The run's parameters are stored as run information. Every
change and deletion is recorded: both layouts record the same.

A loop recording also ends by itself when the plant stops on a fault (a `/hdd/fault` event of `hdd_plant` with
action `stop`, sample k): once it holds the event, the plant's /clock, measurement and state of samples 0..k, and
the controller's topics have been quiet for DRAIN_QUIET (what a controller sent before it died or stopped has
arrived). Leaving then also ends the plant's wait for acknowledgements: its writers count a reader that is gone as
having acknowledged, so the run ends well before the writers' next heartbeat (~3 s).

A full filesystem stops the recording safely (exit code EXIT_DISK_FULL): one line names the bag file and the space
left; the recorder publishes a fault event (node rosbag2_recorder, kind disk_full, action stop) on /hdd/fault,
which a bringup watching the recorder or the fault topic answers by stopping the loop, and writes it into the bag
where it still fits (the chunk that did not fit was dropped, which freed its space); then the bag is closed as far
as space allows (bag/writer.py): every complete chunk is kept and read back, with a "bag truncated" warning when
its summary did not fit.

Run information (`--run-info FILE.json`, a flat string map: scenario, seed, versions, every node parameter)
is stored both as the MCAP metadata record `run_info` (written first, so it survives a crash) and in
metadata.yaml's custom_data.

`--serve` records one bag after another in one process (the main job's runs, hdd_tools.rostools.managed_graph):
its subscriptions stay matched between runs, so a run needs no recorder start-up nor discovery. The bags are
switched over stdin and stdout (bag_switch.py). A bag's /parameter_events before its first /clock are left out:
they are the manager setting the run's parameters just before it opens the bag (a recorder started per run never
heard them).
"""
from __future__ import annotations

import json
import argparse
import sys
import threading
import time
from pathlib import Path
from time import time_ns
from datetime import datetime

from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
from rclpy.serialization import serialize_message
from rclpy.task import Future
from rosgraph_msgs.msg import Clock

from hdd_common.ros.loop_transport import IntraProcessBus
from hdd_common import topics
from hdd_common.ros import wire
from hdd_common.node_cli import split_ros_args
from hdd_common.ros.ros_runtime import DRAIN_QUIET, StartupError, run_node
from hdd_interfaces.msg import FaultEvent
from hdd_tools.bag import BagDiskFullError, BagError, BagWriter
from hdd_tools.bag.metadata import qos_profile
from hdd_tools.standins.action_topics import (HIDDEN_TOPICS_WARNING, action_message_definition, excluded,
                                              message_class, topic_is_hidden, wanted)
from hdd_tools.standins.bag_switch import BagSwitch
from hdd_tools.standins.recorder_args import parse_args

PARAMETER_EVENTS = "/parameter_events"
PLANT_TOPICS = (topics.CLOCK, topics.MEASUREMENT, topics.PLANT_STATE)  # one message per sample 0..k, also k
CONTROLLER_TOPICS = tuple(t for t in topics.LOOP_TOPICS if t not in PLANT_TOPICS)
EXIT_DISK_FULL = 3  # the bag's filesystem is full: recording stopped, the bag closed as far as space allows
DISK_FULL_KIND = "disk_full"
# As the loop nodes publish their fault events: reliable, transient local (a late subscriber still gets them).
FAULT_QOS = QoSProfile(depth=1000, reliability=ReliabilityPolicy.RELIABLE, durability=DurabilityPolicy.TRANSIENT_LOCAL)
STOP_CHECK_PERIOD = 0.05  # s: once the plant stopped, how often the recorder looks whether it holds everything


def plant_stop_sample(event: object) -> int | None:
    """The last sample k of a plant that stopped on this fault event (its action `stop`), or None."""
    if getattr(event, "node", "") == "hdd_plant" and getattr(event, "action", "") == "stop":
        return int(event.sample)
    return None


def _only_declarations(data: bytes) -> bool:
    """A ParameterEvent that declares parameters and changes or deletes none."""
    from rcl_interfaces.msg import ParameterEvent
    from rclpy.serialization import deserialize_message

    try:
        event = deserialize_message(data, ParameterEvent)
    except Exception:  # noqa: BLE001 - unreadable: record it, as any other message
        return False
    return bool(event.new_parameters) and not event.changed_parameters and not event.deleted_parameters


def subscription_policies(infos: list) -> dict:
    """Reliability and durability of the recorder's subscription to a topic with these publishers, as rosbag2's
    adapt_request_to_offers: reliable / transient local only when every publisher offers it. A reliable reader of a
    best-effort writer matches nothing and both sides warn of incompatible QoS (the display mirrors did)."""
    reliable = all(info.qos_profile.reliability == ReliabilityPolicy.RELIABLE for info in infos)
    latched = all(info.qos_profile.durability == DurabilityPolicy.TRANSIENT_LOCAL for info in infos)
    return {"reliability": ReliabilityPolicy.RELIABLE if reliable else ReliabilityPolicy.BEST_EFFORT,
            "durability": DurabilityPolicy.TRANSIENT_LOCAL if latched else DurabilityPolicy.VOLATILE}


def _qos_dict(qos: QoSProfile) -> dict:
    history = {HistoryPolicy.KEEP_ALL: "keep_all", HistoryPolicy.KEEP_LAST: "keep_last"}.get(qos.history, "unknown")
    reliability = "best_effort" if qos.reliability == ReliabilityPolicy.BEST_EFFORT else "reliable"
    durability = "transient_local" if qos.durability == DurabilityPolicy.TRANSIENT_LOCAL else "volatile"
    return qos_profile(depth=int(qos.depth), reliability=reliability, durability=durability, history=history)


class RecorderNode(Node):
    def __init__(self, args: argparse.Namespace, bus: IntraProcessBus | None = None, **node_kwargs) -> None:
        """``bus``: composed mode — topics with an in-process publisher on the bus are taken from it, not DDS."""
        super().__init__("rosbag2_recorder", **node_kwargs)
        self.bus = bus
        self.done = Future()  # records until SIGINT/SIGTERM
        self.executor_kind = args.executor
        self.args = args
        self.wanted = set(args.topics)
        self.hidden_warned = False
        self.subscriptions_by_topic: dict[str, object] = {}
        # What each recorded topic's channel is made of (type, offered QoS, type hash, schema): a new bag gets them all.
        self.channels: dict[str, tuple[str, list, str, str | None]] = {}
        self.channels_lock = threading.Lock()  # serve: a bag is opened by the stdin thread while discovery adds topics
        self.writer: BagWriter | None = None  # None between the bags of --serve: what arrives then is not recorded
        self.stop_check = None
        self.pub_fault = self.create_publisher(FaultEvent, topics.FAULT, FAULT_QOS)
        self.switch: BagSwitch | None = None
        self.close_requested = False  # serve: close the open bag (BagSwitch sets it, the discovery timer does it)
        if args.serve:
            self._reset(0)
            self.switch = BagSwitch(self)
        else:
            out = args.output or datetime.now().strftime("rosbag2_%Y_%m_%d-%H_%M_%S")
            try:
                self.open_bag(out, args.run_info, int(args.expect_samples), args.custom_data)
            except (BagError, OSError, ValueError) as exc:
                raise StartupError(str(exc)) from None
        self._discover()
        self.discovery = self.create_timer(0.02, self._discover)

    def _reset(self, expect_samples: int) -> None:
        """A bag's counters, as a recorder started for it has them."""
        if self.stop_check is not None:
            self.destroy_timer(self.stop_check)
            self.stop_check = None
        self.sim_time_ns = 0
        self.count = 0
        self.expect_samples = expect_samples
        # /clock too: the bag is checked for it. Zeroed in place: the message callbacks hold this dict.
        self.loop_counts: dict[str, int] = getattr(self, "loop_counts", {})
        self.loop_counts.update(dict.fromkeys((*topics.LOOP_TOPICS, topics.CLOCK), 0))
        self.plant_stopped_at: int | None = None  # last sample of a plant stopped by a fault (loop recordings)
        self.controller_heard = time.monotonic()  # wall time of the last message on a controller topic
        self.disk_full = False
        self.bag_complete = False  # a loop recording holds everything it waits for (serve: the bag is closed)

    def open_bag(self, out: str, run_info_file: str | None, expect_samples: int, custom_data: list[str]) -> None:
        """Start recording into a new bag ``out`` (raises BagError, OSError, ValueError). Serve: only while none is
        open, from the stdin thread; messages are written from the moment ``self.writer`` is set."""
        run_info: dict[str, str] = {}
        if run_info_file:
            try:
                with open(run_info_file, encoding="utf-8") as f:
                    run_info = {str(k): str(v) for k, v in json.load(f).items()}
            except (OSError, ValueError, AttributeError) as exc:
                raise ValueError(f"--run-info {run_info_file}: {exc}") from None
        run_info.update(dict(item.split("=", 1) for item in custom_data))
        writer = BagWriter(out, compression=self.args.compression_format or None)
        if run_info:
            writer.add_metadata("run_info", run_info)
        for key, value in run_info.items():
            writer.set_custom_data(key, value)
        if self.args.use_sim_time:  # `ros2 bag info` then shows simulated seconds, not a 1970 date
            writer.set_custom_data("log_time", "simulated")
        self._reset(expect_samples)
        with self.channels_lock:
            for name, (type_name, offered, type_hash, schema) in self.channels.items():
                # The publishers there now, as a recorder started now would list them.
                now = [_qos_dict(info.qos_profile) for info in self.get_publishers_info_by_topic(name)]
                writer.add_topic(name, type_name, now or offered, type_hash, schema_text=schema)
            self.writer = writer
        self.get_logger().info(f"Recording to '{out}'")

    def _discover(self) -> None:
        if self.close_requested and self.switch is not None:
            self.close_requested = False
            if self.writer is not None:
                self._complete(0)
            self.switch.idle()
        for name, types in self.get_topic_names_and_types():
            if name in self.subscriptions_by_topic or excluded(name, self.args.exclude_topics, self.args.exclude_pattern):
                continue
            if not wanted(name, self.wanted, self.args.include_hidden_topics):
                if (topic_is_hidden(name) and (not self.wanted or name in self.wanted) and not self.hidden_warned
                        and not self.args.include_hidden_topics):
                    self.hidden_warned = True  # rosbag2 warns once too
                    self.get_logger().warning(HIDDEN_TOPICS_WARNING)
                continue
            infos = self.get_publishers_info_by_topic(name)
            if not infos:
                continue  # only subscribers so far: the type may not be what gets published
            type_name = types[0]
            try:
                msg_type = message_class(type_name)
                schema = action_message_definition(type_name) if "/action/" in type_name else None
            except (ImportError, AttributeError, ValueError, BagError):
                self.get_logger().warning(f"cannot record {name}: type {type_name} is not importable")
                self.subscriptions_by_topic[name] = None
                continue
            offered = [_qos_dict(info.qos_profile) for info in infos]
            type_hash = str(getattr(infos[0], "topic_type_hash", "") or "")
            type_hash = type_hash if type_hash.startswith("RIHS01_") else ""
            with self.channels_lock:
                self.channels[name] = (type_name, offered, type_hash, schema)
                if self.writer is not None:
                    self.writer.add_topic(name, type_name, offered, type_hash, schema_text=schema)
            qos = QoSProfile(depth=topics.RECORDER_DEPTH, **subscription_policies(infos))
            if self.bus is not None and self.bus.serves(name):
                self.subscriptions_by_topic[name] = self.bus.subscribe(name, self._writer_for(name, msg_type))
                self.get_logger().info(f"Subscribed to topic '{name}' (intra-process)")
                continue
            self.subscriptions_by_topic[name] = self.create_subscription(
                msg_type, name, self._writer_for(name, msg_type), qos, raw=True)
            self.get_logger().info(f"Subscribed to topic '{name}'")

    def _writer_for(self, topic: str, msg_type: type | None = None):  # a callback closure
        # Called for every message (5 per loop sample): everything that can be is bound here, once.
        use_sim = self.args.use_sim_time
        counted = topic in self.loop_counts
        counts = self.loop_counts
        from_controller = topic in CONTROLLER_TOPICS

        def on_message(data: bytes) -> None:
            # No MessageInfo: rclpy 7.1's EventsExecutor fails ("null argument to internal routine") on raw
            # subscriptions whose callback takes it. Receive time is taken here instead.
            writer = self.writer
            if writer is None or self.disk_full:
                return
            now = time_ns()
            try:
                writer.write(topic, data, self.sim_time_ns if use_sim else now, now)
            except BagDiskFullError as exc:
                self._stop_for_disk_full(exc)
                return
            self.count += 1
            if counted:
                n = counts[topic] = counts[topic] + 1
                if n == self.expect_samples:
                    self._check_complete()
                if from_controller:
                    self.controller_heard = time.monotonic()

        def on_clock(data: bytes) -> None:
            try:
                try:
                    sec, nanosec = wire.decode_clock(data)
                except ValueError:  # not our layout (big-endian, XCDR2...): rclpy reads it
                    sec, nanosec = wire.decode_or_fallback(data, wire.decode_clock, Clock)
                self.sim_time_ns = sec * 1_000_000_000 + nanosec
            except ValueError:  # unreadable: still recorded, at the last simulated time
                pass
            on_message(data)

        def on_parameter_event(data: bytes) -> None:
            if _only_declarations(data) or (self.switch is not None and not self.loop_counts[topics.CLOCK]):
                return  # heard or not depending on discovery and executor order (see the module docstring)
            on_message(data)

        def on_fault(data: bytes) -> None:
            if self.writer is None:
                return  # serve, between bags: a new subscription's transient-local history is no run's end
            on_message(data)
            try:
                from rclpy.serialization import deserialize_message

                stopped = plant_stop_sample(deserialize_message(data, msg_type))
            except Exception:  # noqa: BLE001 - unreadable: recorded, and the run ends as any other
                return
            if stopped is not None:
                self._plant_stopped(stopped)

        if topic == topics.CLOCK and use_sim:
            return on_clock
        if topic == topics.FAULT and self.expect_samples > 0 and msg_type is not None:
            return on_fault
        if topic == PARAMETER_EVENTS and self.expect_samples > 0:
            return on_parameter_event
        return on_message

    def expect(self, samples: int) -> None:
        """Stop once every loop topic has ``samples`` messages (a run that ended early: fewer than planned)."""
        self.expect_samples = samples
        self._check_complete()

    def _check_complete(self) -> None:
        n = self.expect_samples
        if n > 0 and not self.bag_complete and all(c >= n for c in self.loop_counts.values()):
            self._complete(0)

    def _complete(self, code: int) -> None:
        """The loop recording holds everything (or cannot go on, ``code``): the process ends with ``code``; serve:
        the bag is closed and the next one awaited."""
        self.bag_complete = True
        if self.stop_check is not None:
            self.destroy_timer(self.stop_check)
            self.stop_check = None
        if self.switch is None:
            if not self.done.done():
                self.done.set_result(code)
            return
        writer, self.writer = self.writer, None
        closed = self._close_writer(writer) if writer is not None else 0
        self.switch.closed(writer.bag_dir if writer is not None else Path(), code or closed)

    def _plant_stopped(self, k: int) -> None:
        """The plant stopped on a fault at sample k: nothing after k comes. End once the bag holds all of it."""
        if self.plant_stopped_at is not None or self.bag_complete:
            return
        self.plant_stopped_at = k
        self.get_logger().info(f"the plant stopped on a fault at sample {k}: recording until its samples 0..{k} "
                               "are held and the controller is quiet")
        self._check_stopped()
        if not self.bag_complete:
            self.stop_check = self.create_timer(STOP_CHECK_PERIOD, self._check_stopped)

    def _check_stopped(self) -> None:
        k = self.plant_stopped_at
        if k is None or self.bag_complete:
            return
        if any(self.loop_counts[t] < k + 1 for t in PLANT_TOPICS):
            # Still on its way (the recorder may lag the loop); the controller's messages of those samples too.
            self.controller_heard = max(self.controller_heard, time.monotonic() - DRAIN_QUIET / 2)
            return
        if time.monotonic() - self.controller_heard < DRAIN_QUIET:
            return
        self.get_logger().info(f"holding the plant's samples 0..{k} and the fault event: recording complete")
        self._complete(0)

    def _stop_for_disk_full(self, exc: BagDiskFullError) -> None:
        """Stop recording: one line, a fault event (published, and in the bag where it fits), exit EXIT_DISK_FULL."""
        self.disk_full = True
        lost = self.writer.lost_messages if self.writer is not None else 0
        self.get_logger().error(f"{exc}; recording stopped ({lost} messages of the last chunk dropped)")
        event = FaultEvent(node="rosbag2_recorder", kind=DISK_FULL_KIND, action="stop", detail=str(exc))
        held = self.loop_counts[topics.MEASUREMENT] - lost  # roughly: the chunk dropped held all topics
        event.sample = max(held - 1, 0)
        event.stamp.sec, event.stamp.nanosec = divmod(self.sim_time_ns, 1_000_000_000)
        self.pub_fault.publish(event)
        if topics.FAULT in self.subscriptions_by_topic and self.writer is not None:
            now = time_ns()
            try:  # into the chunk now open, written at close if it fits
                self.writer.write(topics.FAULT, serialize_message(event), self.sim_time_ns or now, now)
            except BagError:
                pass
        if not self.bag_complete:
            self._complete(EXIT_DISK_FULL)

    def _close_writer(self, writer: BagWriter) -> int:
        """Finalise a bag; EXIT_DISK_FULL when some of it did not fit (one line said so), else 0."""
        code = 0
        try:
            writer.close()
        except BagDiskFullError as exc:
            if not self.disk_full:
                self.get_logger().error(str(exc))
            code = EXIT_DISK_FULL
        print(f"[rosbag2_recorder] Recording stopped: {self.count} messages", file=sys.stderr)
        return EXIT_DISK_FULL if self.disk_full else code

    def close(self) -> int:
        """Finalise the bag open now (none: 0)."""
        if self.switch is not None:
            self.switch.stop()
        writer, self.writer = self.writer, None
        return 0 if writer is None else self._close_writer(writer)


def main(argv: list[str] | None = None) -> int:
    argv, ros_args = split_ros_args(sys.argv[1:] if argv is None else argv)
    args = parse_args(argv)
    # After SIGINT/SIGTERM, what already arrived is written before the bag is closed (a bringup stops the recorder
    # right after the plant, whose last samples may still sit in the subscriptions' queues).
    return run_node("ros2 bag record", lambda: RecorderNode(args), ["ros2_bag_record", *ros_args],
                    drain_progress=lambda node: node.count, exit_process=True)


if __name__ == "__main__":
    sys.exit(main())
