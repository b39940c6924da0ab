"""`ros2 bag record -a` on a loop started with `ros2 run`, then `ros2 bag play` of that bag beside a reliable echo.

As a user does it, every process a real subprocess of our ros2cli_lite on the test's domain: the recorder first, then
`ros2 run hdd_controller_pkg pd` and `ros2 run hdd_plant_pkg plant` for SAMPLES samples. The display mirrors are
hidden topics (hdd_common.display), so `-a` leaves them out as rosbag2 does: no incompatible-QoS warning in any
process and no topic recorded without messages but the event topics of a clean run. Then the bag is played at rate 1 while
`ros2 topic echo --qos-reliability reliable` listens, started before the player: it receives every measurement.
Oracles: the sample count asked of the plant; the bag's own measurement payloads, byte for byte against the echo's
sample indices.
"""
from __future__ import annotations

import os
import signal
import subprocess
import time
from pathlib import Path

import pytest

pytest.importorskip("rclpy")
from graph_helpers import ros2cli_lite, start_logged
from hdd_common.display import DISPLAY_PREFIX
from hdd_tools.bag import open_bag

from hdd_common import topics

SAMPLES = 600


def _start(env: dict[str, str], log: Path, *args: str) -> subprocess.Popen:
    return start_logged(ros2cli_lite(*args), log, env)


def _wait_text(log: Path, text: str, proc: subprocess.Popen, timeout: float = 120.0) -> None:
    deadline = time.monotonic() + timeout
    while text not in log.read_text(errors="replace"):
        assert proc.poll() is None and time.monotonic() < deadline, log.read_text(errors="replace")
        time.sleep(0.05)


def _stop(proc: subprocess.Popen, sig: int = signal.SIGTERM) -> int:
    if proc.poll() is None:
        os.killpg(proc.pid, sig)
    return proc.wait(60)


@pytest.fixture(scope="module")
def recorded(tmp_path_factory):
    from hdd_tools.rostools.ros_domain import take_free_domain

    root = tmp_path_factory.mktemp("ros2_run_record")
    domain, fd = take_free_domain()
    env = dict(os.environ, ROS_DOMAIN_ID=str(domain), HDD_FORCE_ROS2CLI_LITE="1", PYTHONUNBUFFERED="1")
    env.setdefault("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
    logs = {name: root / f"{name}.log" for name in ("recorder", "controller", "plant")}
    procs = []
    try:
        recorder = _start(env, logs["recorder"], "bag", "record", "-a", "-o", str(root / "bag"))
        procs.append(recorder)
        _wait_text(logs["recorder"], "Subscribed to topic '/rosout'", recorder)
        controller = _start(env, logs["controller"], "run", "hdd_controller_pkg", "pd")
        procs.append(controller)
        _wait_text(logs["controller"], "controller ready", controller)
        plant = _start(env, logs["plant"], "run", "hdd_plant_pkg", "plant", "--ros-args", "-p",
                       f"num_samples:={SAMPLES}")
        procs.append(plant)
        assert plant.wait(300) == 0, logs["plant"].read_text(errors="replace")
        # The recorder may lag the loop: stop it once it subscribed everywhere and the run's last sample is in.
        _wait_text(logs["recorder"], f"Subscribed to topic '{topics.FAULT}'", recorder)
        assert _stop(recorder, signal.SIGINT) == 0, logs["recorder"].read_text(errors="replace")
        yield root / "bag", logs, env
    finally:
        for proc in procs:
            _stop(proc)
        os.close(fd)


def test_record_all_prints_no_qos_warning_and_records_no_empty_topic(recorded):
    bag_dir, logs, _ = recorded
    for name, log in logs.items():
        text = log.read_text(errors="replace")
        assert "incompatible" not in text.lower(), f"{name}: {text}"
    bag = open_bag(bag_dir)
    counts = {name: info.count for name, info in bag.topics.items()}
    assert not [name for name in counts if name.startswith(DISPLAY_PREFIX)]
    # Event topics carry nothing in a clean run once the nodes are up (rosbag2 lists such topics with 0 messages
    # too): the fault topic, parameter events, and the managed nodes' lifecycle transition events (their
    # autostart transitions may come before the recorder subscribes); every other topic has messages.
    events = {topics.FAULT, "/parameter_events", "/hdd_plant/transition_event", "/hdd_controller/transition_event"}
    assert {name for name, count in counts.items() if count == 0} <= events
    assert counts[topics.MEASUREMENT] == SAMPLES


def test_reliable_echo_beside_play_at_rate_1_gets_every_message(recorded, tmp_path):
    bag_dir, _, env = recorded
    expected = [bytes(m.data) for m in open_bag(bag_dir).messages(topics=[topics.MEASUREMENT])]
    log = tmp_path / "echo.log"
    echo = _start(env, log, "topic", "echo", topics.MEASUREMENT, "hdd_interfaces/msg/Measurement",
                  "--qos-reliability", "reliable", "--csv")
    try:
        # echo subscribes at once (its type given); the player's discovery wait finds and matches it
        play = subprocess.run(ros2cli_lite("bag", "play", str(bag_dir), "--topics", topics.MEASUREMENT), env=env,
                              capture_output=True, text=True, timeout=120, stdin=subprocess.DEVNULL)
        assert play.returncode == 0, play.stderr
        deadline = time.monotonic() + 60
        while len(log.read_text(errors="replace").splitlines()) < len(expected) and time.monotonic() < deadline:
            time.sleep(0.1)
    finally:
        _stop(echo, signal.SIGINT)
    lines = log.read_text(errors="replace").splitlines()
    assert len(lines) == len(expected) == SAMPLES, play.stderr
    # --csv flattens stamp.sec, stamp.nanosec, sample, sample_time, y: column 2 against the bag's sample indices
    from rclpy.serialization import deserialize_message

    from hdd_interfaces.msg import Measurement

    samples = [deserialize_message(data, Measurement).sample for data in expected]
    assert [int(line.split(",")[2]) for line in lines] == samples
