"""`ros2 bag record -a` + `ros2 bag play <bag> --rate 2` with no other option records every loop message,
`ros2 bag info` says a loop bag's stamps are simulated time, and the multi-process and composed layouts record the
same /parameter_events.

The source bags come from real 2000-sample PD runs (both layouts); recorder and player are real subprocesses of our
ros2cli_lite on a ROS_DOMAIN_ID of the test (`ros_domain` fixture). Oracle: the source bag's messages, byte for byte.
"""
from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

pytest.importorskip("rclpy")
from hdd_common import topics
from hdd_tools.bag import open_bag

SAMPLES = 2000
LOOP = (*topics.LOOP_TOPICS, topics.CLOCK)


def _ros2(*args: str) -> list[str]:
    return [sys.executable, "-m", "hdd_tools.standins.ros2cli_lite", *args]


def _env() -> dict[str, str]:
    return dict(os.environ, HDD_FORCE_ROS2CLI_LITE="1", PYTHONUNBUFFERED="1")


@pytest.fixture(scope="module")
def loop_bags(tmp_path_factory) -> dict[str, Path]:
    """The bags of one short PD run in each layout (each run on its own locked domain)."""
    from hdd_tools.engine.run_config import build_run_config
    from hdd_tools.rostools.composed import run_composed
    from hdd_tools.rostools.graph_runner import run_graph
    from hdd_tools.rostools.ros_domain import take_free_domain

    root = tmp_path_factory.mktemp("record_play")
    cfg = build_run_config("step", "pd", overrides=[f"num_samples:={SAMPLES}"])
    bags = {}
    old = os.environ.get("ROS_DOMAIN_ID")
    for layout, run in (("graph", run_graph), ("composed", run_composed)):
        domain, fd = take_free_domain()
        os.environ["ROS_DOMAIN_ID"] = str(domain)
        try:
            bags[layout] = run(cfg, root / layout).bag
        finally:
            os.close(fd)
    if old is None:
        os.environ.pop("ROS_DOMAIN_ID", None)
    else:
        os.environ["ROS_DOMAIN_ID"] = old
    return bags


def _messages(bag: Path) -> dict[str, list[bytes]]:
    out: dict[str, list[bytes]] = {t: [] for t in LOOP}
    for msg in open_bag(bag).messages(topics=list(LOOP)):
        out[msg.topic].append(bytes(msg.data))
    return out


def test_record_all_then_play_at_rate_2_records_every_loop_message(ros_domain, loop_bags, tmp_path):
    source = loop_bags["graph"]
    out = tmp_path / "rerecorded"
    log = tmp_path / "recorder.log"
    with open(log, "wb") as sink:
        recorder = subprocess.Popen(_ros2("bag", "record", "-a", "-o", str(out)), env=_env(), stdout=sink,
                                    stderr=subprocess.STDOUT, start_new_session=True)
    try:
        deadline = time.monotonic() + 60
        while b"Subscribed to topic '/rosout'" not in log.read_bytes():  # up and discovering
            assert recorder.poll() is None and time.monotonic() < deadline, log.read_text(errors="replace")
            time.sleep(0.05)
        play = subprocess.run(_ros2("bag", "play", str(source), "--rate", "2"), env=_env(), capture_output=True,
                              text=True, timeout=120, stdin=subprocess.DEVNULL)
        assert play.returncode == 0 and "Traceback" not in play.stderr, play.stderr
    finally:
        os.killpg(recorder.pid, signal.SIGINT)
        recorder.wait(timeout=30)
    assert recorder.returncode == 0, log.read_text(errors="replace")
    expected, got = _messages(source), _messages(out)
    assert {t: len(v) for t, v in expected.items()} == dict.fromkeys(LOOP, SAMPLES)
    assert {t: len(v) for t, v in got.items()} == dict.fromkeys(LOOP, SAMPLES)
    assert got == expected  # the same bytes in the same order, topic by topic


def test_bag_info_says_simulated_time(loop_bags):
    result = subprocess.run(_ros2("bag", "info", str(loop_bags["graph"])), env=_env(), capture_output=True,
                            text=True, timeout=60)
    assert result.returncode == 0, result.stderr
    lines = {line.split(":", 1)[0]: line for line in result.stdout.splitlines() if line.startswith(("Start", "End"))}
    assert lines["Start"] == "Start:             0.000000000 s simulated time (0.000000000)"
    end_s = (SAMPLES - 1) * 50e-6
    assert lines["End"] == f"End:               {end_s:.9f} s simulated time ({end_s:.9f})"
    assert "1970" not in result.stdout


def test_both_layouts_record_the_same_parameter_events(loop_bags):
    counts = {layout: open_bag(bag).topics["/parameter_events"].count for layout, bag in loop_bags.items()}
    assert counts == {"graph": 0, "composed": 0}  # no change during these runs; start-up declarations left out


def test_play_help_has_no_double_percent():
    result = subprocess.run(_ros2("bag", "play", "--help"), env=_env(), capture_output=True, text=True, timeout=60)
    assert result.returncode == 0 and "10%" in result.stdout and "%%" not in result.stdout
    assert "--delay" in result.stdout and "--wait-for-all-acked" in result.stdout
