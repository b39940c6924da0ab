"""`ros2 bag play` (hdd_tools.standins.player_node through the ros2cli_lite `bag` verb) against a raw subscriber.

A bag of CDR Measurement / VcmCommand messages is written with BagWriter; the player runs in a subprocess (its own
ROS_DOMAIN_ID from the `ros_domain` fixture) and a raw, reliable keep-all subscriber in this process must receive
exactly the recorded bytes, in the recorded order, per topic.
"""
from __future__ import annotations

import os
import subprocess
import sys
import threading
import time
from pathlib import Path

import pytest

rclpy = pytest.importorskip("rclpy")
hdd_msgs = pytest.importorskip("hdd_interfaces.msg")

from rclpy.executors import SingleThreadedExecutor
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
from rclpy.serialization import serialize_message
from rclpy.signals import SignalHandlerOptions

from hdd_tools.bag import BagWriter, open_bag, qos_profile

REPO = Path(__file__).resolve().parents[2]
T0_NS = 1_700_000_000_000_000_000
N = 250  # messages per topic
DT_NS = 10_000_000  # 10 ms between samples: a 2.5 s bag, 0.125 s at --rate 20
MEAS, CMD = "/hdd/measurement", "/hdd/command"
TYPES = {MEAS: hdd_msgs.Measurement, CMD: hdd_msgs.VcmCommand}
RATE = "20"


def _write_bag(bag_dir: Path, n: int = N, chunk_size: int = 768 * 1024) -> dict[str, list[bytes]]:
    expected: dict[str, list[bytes]] = {MEAS: [], CMD: []}
    with BagWriter(bag_dir, chunk_size=chunk_size, msg_search_paths=[REPO / "hdd_interfaces"]) as w:
        w.add_topic(MEAS, "hdd_interfaces/msg/Measurement", [qos_profile()])
        # as recorded from a remote Fast-DDS publisher: history unknown, depth 0
        w.add_topic(CMD, "hdd_interfaces/msg/VcmCommand", [qos_profile(depth=0, history="unknown")])
        for k in range(n):
            t = T0_NS + k * DT_NS
            m = hdd_msgs.Measurement(sample=k, sample_time=1e-4, y=1e-9 * k * k)
            m.stamp.sec, m.stamp.nanosec = divmod(t, 1_000_000_000)
            c = hdd_msgs.VcmCommand(sample=k, sample_time=1e-4, u=0.01 * k - 1.0, u_raw=0.02 * k,
                                    saturated=k % 7 == 0)
            c.stamp.sec, c.stamp.nanosec = divmod(t + 20_000, 1_000_000_000)
            for topic, msg, log in ((MEAS, m, t + 50_000), (CMD, c, t + 80_000)):
                data = serialize_message(msg)
                w.write(topic, data, log, log - 10_000)
                expected[topic].append(data)
    return expected


@pytest.fixture(scope="module")
def recorded(tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, dict[str, list[bytes]]]:
    bag = tmp_path_factory.mktemp("play") / "run"
    return bag, _write_bag(bag)


class Receiver:
    """Raw reliable keep-all subscriptions spun in a background thread; collects bytes per topic."""

    def __init__(self, topics: dict[str, type]) -> None:
        self.context = rclpy.Context()
        rclpy.init(context=self.context, domain_id=int(os.environ["ROS_DOMAIN_ID"]),
                   signal_handler_options=SignalHandlerOptions.NO)
        self.node = rclpy.create_node("bag_play_test_receiver", context=self.context)
        qos = QoSProfile(history=HistoryPolicy.KEEP_ALL, reliability=ReliabilityPolicy.RELIABLE,
                         durability=DurabilityPolicy.VOLATILE)
        self.got: dict[str, list] = {t: [] for t in topics}
        self.lock = threading.Lock()
        for topic, cls in topics.items():
            self.node.create_subscription(cls, topic, self._cb(topic), qos, raw=True)
        self.executor = SingleThreadedExecutor(context=self.context)
        self.executor.add_node(self.node)
        self.thread = threading.Thread(target=self._spin, daemon=True)
        self.thread.start()

    def _cb(self, topic: str):
        def cb(data) -> None:
            with self.lock:
                self.got[topic].append(bytes(data))
        return cb

    def _spin(self) -> None:
        while self.context.ok():
            try:
                self.executor.spin_once(timeout_sec=0.05)
            except Exception:  # noqa: BLE001 - context shut down while spinning
                return

    def counts(self) -> dict[str, int]:
        with self.lock:
            return {t: len(v) for t, v in self.got.items()}

    def wait_for(self, want: dict[str, int], timeout: float) -> None:
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline and any(self.counts()[t] < n for t, n in want.items()):
            time.sleep(0.02)

    def close(self) -> None:
        self.executor.shutdown(timeout_sec=1.0)
        self.node.destroy_node()
        rclpy.try_shutdown(context=self.context)
        self.thread.join(timeout=2.0)


def _play(*args: str, timeout: float = 30.0) -> subprocess.CompletedProcess:
    env = dict(os.environ, HDD_FORCE_ROS2CLI_LITE="1")
    env["PYTHONPATH"] = os.pathsep.join(
        [str(REPO / "hdd_tools"), *filter(None, [env.get("PYTHONPATH")])])
    return subprocess.run([sys.executable, "-m", "hdd_tools.standins.ros2cli_lite", "bag", "play", *args],
                          env=env, capture_output=True, text=True, timeout=timeout, stdin=subprocess.DEVNULL)


@pytest.fixture
def receiver_factory(ros_domain: int):
    made: list[Receiver] = []

    def make(topics: dict[str, type]) -> Receiver:
        r = Receiver(topics)
        made.append(r)
        return r

    yield make
    for r in made:
        r.close()


def test_play_republishes_recorded_bytes_in_order(recorded, receiver_factory) -> None:
    bag, expected = recorded
    rx = receiver_factory(TYPES)
    proc = _play(str(bag), "--rate", RATE, "--wait-for-subscribers", "10")
    assert proc.returncode == 0, proc.stderr
    assert "Traceback" not in proc.stderr
    rx.wait_for({MEAS: N, CMD: N}, timeout=5.0)
    with rx.lock:
        got = {t: list(v) for t, v in rx.got.items()}
    for topic in (MEAS, CMD):
        assert len(got[topic]) == N, f"{topic}: {len(got[topic])} of {N} received"
        assert got[topic] == expected[topic], f"{topic}: payloads differ or out of order"


def test_topics_filter_and_remap(recorded, receiver_factory) -> None:
    bag, expected = recorded
    rx = receiver_factory({MEAS: TYPES[MEAS], CMD: TYPES[CMD], "/replay/command": TYPES[CMD]})
    proc = _play(str(bag), "--rate", RATE, "--topics", CMD, "--remap", f"{CMD}:=/replay/command",
                 "--wait-for-subscribers", "10")
    assert proc.returncode == 0, proc.stderr
    rx.wait_for({"/replay/command": N}, timeout=5.0)
    time.sleep(0.3)  # anything wrongly published on the other topics would have arrived by now
    with rx.lock:
        assert rx.got["/replay/command"] == expected[CMD]
        assert rx.got[MEAS] == [] and rx.got[CMD] == []


def test_start_offset_and_clock(recorded, receiver_factory) -> None:
    from rosgraph_msgs.msg import Clock

    bag, expected = recorded
    rx = receiver_factory({MEAS: TYPES[MEAS], "/clock": Clock})
    clocks: list[int] = []
    rx.node.create_subscription(Clock, "/clock", lambda m: clocks.append(m.clock.sec * 10**9 + m.clock.nanosec),
                                10)
    # the bag starts at the first measurement (T0 + 50 us): 1.5 s in skips the first 150 samples
    proc = _play(str(bag), "--rate", "5", "--topics", MEAS, "--start-offset", "1.5", "--clock", "200",
                 "--wait-for-subscribers", "10")
    assert proc.returncode == 0, proc.stderr
    rx.wait_for({MEAS: N - 150}, timeout=5.0)
    with rx.lock:
        assert rx.got[MEAS] == expected[MEAS][150:]
    assert len(clocks) >= 5
    start = T0_NS + 50_000 + 1_500_000_000
    assert all(start <= c <= T0_NS + N * DT_NS for c in clocks), (clocks[0], clocks[-1])
    assert clocks == sorted(clocks)


def _one_line_error(proc: subprocess.CompletedProcess) -> str:
    lines = proc.stderr.strip().splitlines()
    assert proc.returncode == 1, proc.stderr
    assert len(lines) == 1, proc.stderr
    assert "Traceback" not in proc.stderr
    assert lines[0].startswith("ros2 bag play: error: ")
    return lines[0]


def test_bad_input_one_line_and_non_zero(tmp_path: Path, ros_domain: int) -> None:
    assert "no such bag" in _one_line_error(_play(str(tmp_path / "missing")))
    foreign = tmp_path / "notes.mcap"
    foreign.write_bytes(b"this is not an mcap file\n" * 50)
    _one_line_error(_play(str(foreign)))
    empty_dir = tmp_path / "empty"
    empty_dir.mkdir()
    assert "not a bag" in _one_line_error(_play(str(empty_dir)))
    zero = tmp_path / "zero.mcap"
    zero.write_bytes(b"")
    _one_line_error(_play(str(zero)))
    bad_rate = _play(str(tmp_path / "missing"), "--rate", "0")
    assert bad_rate.returncode == 2 and "Traceback" not in bad_rate.stderr


def test_truncated_bag_plays_what_was_read(tmp_path: Path, receiver_factory) -> None:
    bag = tmp_path / "cut"
    expected = _write_bag(bag, n=200, chunk_size=2048)
    mcap = bag / "cut_0.mcap"
    data = mcap.read_bytes()
    mcap.write_bytes(data[: len(data) // 2])
    (bag / "metadata.yaml").unlink()  # as after a crash: no metadata.yaml yet
    readable = open_bag(bag)
    assert readable.truncated and 0 < readable.message_count < 400
    n_meas = readable.topics[MEAS].count
    rx = receiver_factory({MEAS: TYPES[MEAS]})
    proc = _play(str(bag), "--rate", "50", "--topics", MEAS, "--wait-for-subscribers", "10")
    assert proc.returncode == 2, proc.stderr
    assert "Traceback" not in proc.stderr
    warnings = [line for line in proc.stderr.splitlines() if line.startswith("ros2 bag play:")]
    assert len(warnings) == 1 and warnings[0].startswith("ros2 bag play: warning: bag truncated")
    rx.wait_for({MEAS: n_meas}, timeout=5.0)
    with rx.lock:
        assert rx.got[MEAS] == expected[MEAS][:n_meas]


def test_playback_qos_rebuilt_from_recorded_offers() -> None:
    from hdd_tools.standins.player_node import UNKNOWN_DEPTH, adapt_offered_qos

    fastdds_remote = qos_profile(depth=0, history="unknown")
    qos, notes = adapt_offered_qos([fastdds_remote])
    assert (qos.history, qos.depth, qos.reliability, qos.durability) == (
        HistoryPolicy.KEEP_LAST, UNKNOWN_DEPTH, ReliabilityPolicy.RELIABLE, DurabilityPolicy.VOLATILE) and not notes
    qos, _ = adapt_offered_qos([qos_profile(depth=200, durability="transient_local")])
    assert (qos.depth, qos.durability) == (200, DurabilityPolicy.TRANSIENT_LOCAL)
    qos, notes = adapt_offered_qos([qos_profile(), qos_profile(reliability="best_effort")], "/t")
    assert qos.reliability == ReliabilityPolicy.BEST_EFFORT and len(notes) == 1
    qos, _ = adapt_offered_qos([])
    assert (qos.depth, qos.reliability) == (UNKNOWN_DEPTH, ReliabilityPolicy.RELIABLE)


def test_topic_selection_options(recorded) -> None:
    from types import SimpleNamespace

    from hdd_tools.standins.player_node import build_parser, select_topics

    fake = SimpleNamespace(topics={"/clock": None, MEAS: None, CMD: None, "/hdd/plant_state": None})

    def chosen(*argv: str) -> list[str]:
        return select_topics(fake, build_parser().parse_args(["bag", *argv]))[0]

    assert chosen() == list(fake.topics)
    assert chosen("--clock") == [MEAS, CMD, "/hdd/plant_state"]  # a recorded /clock is not replayed
    assert chosen("--clock", "5", "--topics", "/clock", MEAS) == [MEAS]
    assert chosen("-e", "/hdd/.*", "-x", ".*state") == [MEAS, CMD]
    assert chosen("--exclude-topics", CMD, "/clock") == [MEAS, "/hdd/plant_state"]
    assert chosen("--topics", "/missing") == []


@pytest.mark.parametrize(("argv", "message"), [
    (["--rate", "0"], "argument -r/--rate: Value 0.0 is less than or equal to zero."),
    (["--rate", "nan"], "argument -r/--rate: Value 'nan' is not a number."),
    (["--rate", "x"], "argument -r/--rate: invalid float value: 'x'"),
    (["--start-offset", "-1"], "argument --start-offset: Value -1.0 is less than zero."),
    (["--delay", "-0.5"], "argument -d/--delay: Value -0.5 is less than zero."),
    (["--wait-for-all-acked", "1.5"], "argument --wait-for-all-acked: invalid int value: '1.5'"),
    (["--wait-for-all-acked", "-3"], "argument --wait-for-all-acked: Value -3 is less than zero."),
])
def test_bad_numbers_refused_in_one_line(argv: list[str], message: str, capsys) -> None:
    from hdd_tools.standins.player_node import build_parser

    with pytest.raises(SystemExit) as exit_:
        build_parser().parse_args(["bag", *argv])
    assert exit_.value.code == 2
    assert capsys.readouterr().err.strip().splitlines()[-1] == f"ros2 bag play: error: {message}"


def test_bounds_accept_their_edges() -> None:
    from hdd_tools.standins.player_node import build_parser

    args = build_parser().parse_args(["bag", "--delay", "0", "--start-offset", "0", "--wait-for-all-acked", "0",
                                      "--rate", "0.01"])
    assert (args.delay, args.start_offset, args.wait_for_all_acked, args.rate) == (0.0, 0.0, 0, 0.01)
