"""The first introspection calls give the full answer, with a fresh daemon and without one (ros2cli_lite).

The reproduction of the report: a lone `ros2 run hdd_controller_pkg pd` on a domain of its own, then calls in a row
from a cold start. Without waiting for discovery to settle, call 1 (which started the daemon) listed the topics and
calls 2 and 3, asking a daemon whose discovery had only begun, listed only /parameter_events; `--no-daemon` calls
were empty with 0.5 s of discovery. Oracles: the topic names of hdd_common.topics that the controller publishes or
subscribes to, its node name, the Seek action's name. Every call is a real subprocess with HDD_FORCE_ROS2CLI_LITE=1.
"""
from __future__ import annotations

import os
import subprocess
import time

import pytest

pytest.importorskip("rclpy")
from graph_helpers import ros2cli_lite, start_logged, stop_groups

from hdd_common import topics

CONTROLLER_TOPICS = {topics.COMMAND, topics.CONTROLLER_STATE, topics.FAULT, topics.MEASUREMENT, "/parameter_events",
                     "/rosout"}
FIRST_CALLS = 3


def _ros2(env: dict[str, str], *args: str) -> subprocess.CompletedProcess:
    result = subprocess.run(ros2cli_lite(*args), env=env, capture_output=True, text=True, timeout=120,
                            stdin=subprocess.DEVNULL)
    assert "Traceback" not in result.stderr, result.stderr
    return result


@pytest.fixture
def lone_controller(ros_domain, tmp_path):
    env = dict(os.environ, HDD_FORCE_ROS2CLI_LITE="1", HDD_ROS2_DAEMON_IDLE="60")
    log = tmp_path / "controller.log"
    proc = start_logged(ros2cli_lite("run", "hdd_controller_pkg", "pd"), log, env)
    try:
        deadline = time.monotonic() + 120
        while "controller ready" not in log.read_text(errors="replace"):
            assert proc.poll() is None and time.monotonic() < deadline, log.read_text(errors="replace")
            time.sleep(0.1)
        _ros2(env, "daemon", "stop")  # a cold start, as in the report
        yield env
    finally:
        _ros2(env, "daemon", "stop")
        stop_groups([proc])


def test_each_first_call_lists_every_topic(lone_controller):
    answers = []
    for _ in range(FIRST_CALLS):
        answers.append(_ros2(lone_controller, "topic", "list"))
    for _ in range(2):
        answers.append(_ros2(lone_controller, "topic", "list", "--no-daemon"))
    for number, result in enumerate(answers, 1):
        assert result.returncode == 0, result.stderr
        listed = set(result.stdout.split())
        assert CONTROLLER_TOPICS <= listed, f"call {number}: {sorted(CONTROLLER_TOPICS - listed)} missing"
    assert len({r.stdout for r in answers}) == 1, [r.stdout for r in answers]


def test_first_node_and_action_calls_are_complete(lone_controller):
    for args in (("node", "list"), ("node", "list", "--no-daemon")):
        result = _ros2(lone_controller, *args)
        assert (result.returncode, result.stdout) == (0, "/hdd_controller\n"), (args, result.stderr)
    for args in (("action", "list"), ("action", "list", "--no-daemon")):
        result = _ros2(lone_controller, *args)
        assert (result.returncode, result.stdout) == (0, "/hdd/seek\n"), (args, result.stderr)
    info = _ros2(lone_controller, "action", "info", "/hdd/seek")
    assert info.stdout == "Action: /hdd/seek\nAction clients: 0\nAction servers: 1\n    /_hdd_seek\n", info.stderr


def test_a_daemon_exits_once_its_domain_is_empty(ros_domain):
    # No node on the domain but the daemon's own: it goes after HDD_ROS2_DAEMON_EMPTY seconds (30 by default), so
    # that no daemon is left per domain ever used.
    env = dict(os.environ, HDD_FORCE_ROS2CLI_LITE="1", HDD_ROS2_DAEMON_EMPTY="1")
    assert _ros2(env, "daemon", "start").stdout == "The daemon has been started\n"
    deadline = time.monotonic() + 60
    while _ros2(env, "daemon", "status").stdout == "The daemon is running\n":
        assert time.monotonic() < deadline, "the daemon of an empty domain did not exit"
        time.sleep(0.5)
