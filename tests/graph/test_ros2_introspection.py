"""`ros2 topic list|info|echo|hz`, `ros2 node list|info` and `ros2 daemon` (our ros2cli_lite) against a running loop.

One long PD run (plant + controller as two processes, no recorder, `run_graph` in a thread) on a locked ROS_DOMAIN_ID
for the module; every command is a real subprocess `python -m hdd_tools.standins.ros2cli_lite ...` with
HDD_FORCE_ROS2CLI_LITE=1. Oracles: the topic names and message classes of hdd_common.topics / hdd_interfaces, the
node names the loop nodes use. The run is ended by `ros2 param set /hdd_plant num_samples 1` and the daemon stopped.
"""
from __future__ import annotations

import os
import signal
import subprocess
import sys
import threading
import time

import pytest
import yaml

pytest.importorskip("rclpy")
from hdd_common import topics
from hdd_interfaces.msg import ControllerState, Measurement
from hdd_tools.rostools.ros_domain import take_free_domain

LOOP_TYPES = {topics.MEASUREMENT: "hdd_interfaces/msg/Measurement", topics.COMMAND: "hdd_interfaces/msg/VcmCommand",
              topics.PLANT_STATE: "hdd_interfaces/msg/PlantState",
              topics.CONTROLLER_STATE: "hdd_interfaces/msg/ControllerState", topics.CLOCK: "rosgraph_msgs/msg/Clock"}


def _cmd(*args: str) -> list[str]:
    return [sys.executable, "-m", "hdd_tools.standins.ros2cli_lite", *args]


@pytest.fixture(scope="module")
def loop(tmp_path_factory):
    """Environment of a running PD loop (long enough for every test; ended at teardown)."""
    from hdd_tools.engine.run_config import build_run_config
    from hdd_tools.rostools.graph_runner import run_graph

    domain, fd = take_free_domain()
    env = dict(os.environ, ROS_DOMAIN_ID=str(domain), ROS_AUTOMATIC_DISCOVERY_RANGE="LOCALHOST",
               HDD_FORCE_ROS2CLI_LITE="1", HDD_ROS2_DAEMON_IDLE="120")
    run_dir = tmp_path_factory.mktemp("introspection") / "run"
    cfg = build_run_config("step", "pd", overrides=["num_samples:=50000000"])
    result: dict = {}
    thread = threading.Thread(
        target=lambda: result.update(run=run_graph(cfg, run_dir, record=False, timeout=900)), daemon=True)
    old = os.environ.get("ROS_DOMAIN_ID")
    os.environ["ROS_DOMAIN_ID"] = str(domain)  # run_graph's children take the domain from our environment
    thread.start()
    try:
        log = run_dir / "logs" / "plant.log"
        deadline = time.monotonic() + 90
        while not (log.exists() and "starting" in log.read_text(errors="replace")):
            assert time.monotonic() < deadline and thread.is_alive(), "the loop did not start"
            time.sleep(0.1)
        # A participant busy with the lock-step loop answers discovery late on a loaded machine (seconds): wait
        # until the daemon's graph holds both nodes and every loop topic (the event), then test.
        subprocess.run(_cmd("daemon", "start"), env=env, capture_output=True, timeout=60)
        while not _discovered(env):
            assert time.monotonic() < deadline + 60, "the daemon never discovered the loop"
            time.sleep(0.2)
        yield env
    finally:
        subprocess.run(_cmd("param", "set", "/hdd_plant", "num_samples", "1", "--no-daemon"), env=env,
                       capture_output=True, timeout=60)
        thread.join(120)
        subprocess.run(_cmd("daemon", "stop"), env=env, capture_output=True, timeout=60)
        if old is None:
            os.environ.pop("ROS_DOMAIN_ID", None)
        else:
            os.environ["ROS_DOMAIN_ID"] = old
        os.close(fd)
    assert "run" in result, "the loop did not end cleanly after num_samples:=1"


def _discovered(env) -> bool:
    nodes = subprocess.run(_cmd("node", "list"), env=env, capture_output=True, text=True, timeout=60).stdout
    names = subprocess.run(_cmd("topic", "list"), env=env, capture_output=True, text=True, timeout=60).stdout
    return nodes.split() == ["/hdd_controller", "/hdd_plant"] and all(t in names.split() for t in LOOP_TYPES)


def ros2(env, *args: str, timeout: float = 60.0) -> subprocess.CompletedProcess:
    result = subprocess.run(_cmd(*args), env=env, capture_output=True, text=True, timeout=timeout,
                            stdin=subprocess.DEVNULL)
    assert "Traceback" not in result.stderr, result.stderr
    return result


def test_node_list_direct_and_through_the_daemon(loop):
    assert ros2(loop, "daemon", "start").stdout == "The daemon is already running\n"  # started by the fixture
    assert ros2(loop, "daemon", "status").stdout == "The daemon is running\n"
    warm = ros2(loop, "node", "list")
    assert (warm.returncode, warm.stdout) == (0, "/hdd_controller\n/hdd_plant\n")  # the daemon's node is hidden
    # A direct call discovers the graph itself within --spin-time: a busy plant may answer late, so a few tries.
    for _ in range(5):
        direct = ros2(loop, "node", "list", "--no-daemon", "--spin-time", "2")
        assert direct.returncode == 0 and direct.stdout in ("/hdd_controller\n/hdd_plant\n", "/hdd_controller\n",
                                                            "/hdd_plant\n", ""), direct.stdout
        if direct.stdout == warm.stdout:
            break
    assert direct.stdout == warm.stdout
    assert "/_ros2cli_daemon_" in ros2(loop, "node", "list", "-a").stdout
    assert ros2(loop, "node", "list", "-c").stdout == "2\n"


def test_topic_list_with_types(loop):
    result = ros2(loop, "topic", "list", "-t")
    assert result.returncode == 0, result.stderr
    listed = dict(line.split(" ", 1) for line in result.stdout.splitlines())
    for name, type_name in LOOP_TYPES.items():
        assert listed[name] == f"[{type_name}]"
    assert list(listed) == sorted(listed)
    assert "/parameter_events" in listed and "/rosout" in listed
    plain = ros2(loop, "topic", "list").stdout.splitlines()
    assert plain == list(listed)


def test_topic_info(loop):
    result = ros2(loop, "topic", "info", topics.MEASUREMENT)
    assert (result.returncode, result.stdout) == (0, f"Type: {LOOP_TYPES[topics.MEASUREMENT]}\nPublisher count: 1\n"
                                                     "Subscription count: 1\n"), result.stderr
    verbose = ros2(loop, "topic", "info", "-v", topics.COMMAND).stdout
    assert "Node name: hdd_controller\n" in verbose and "Endpoint type: PUBLISHER\n" in verbose
    assert "Node name: hdd_plant\n" in verbose and "Endpoint type: SUBSCRIPTION\n" in verbose
    assert "  Reliability: RELIABLE\n" in verbose
    unknown = ros2(loop, "topic", "info", "/no/such/topic")
    assert (unknown.returncode, unknown.stdout, unknown.stderr) == (1, "", "Unknown topic '/no/such/topic'\n")


def test_node_info(loop):
    result = ros2(loop, "node", "info", "/hdd_plant")
    assert result.returncode == 0, result.stderr
    text = result.stdout
    assert text.startswith("/hdd_plant\n  Subscribers:\n    /hdd/command: hdd_interfaces/msg/VcmCommand\n  Publishers:\n")
    for name in (topics.MEASUREMENT, topics.PLANT_STATE, topics.CLOCK):
        assert f"    {name}: {LOOP_TYPES[name]}\n" in text
    assert "  Service Servers:\n" in text and "    /hdd_plant/set_parameters: rcl_interfaces/srv/SetParameters\n" in text
    assert text.endswith("  Action Servers:\n\n  Action Clients:\n\n")
    missing = ros2(loop, "node", "info", "/no_such_node")
    assert (missing.returncode, missing.stderr) == (1, "Unable to find node '/no_such_node'\n")


def test_echo_once_yaml_and_csv(loop):
    result = ros2(loop, "topic", "echo", topics.MEASUREMENT, "--once")
    assert result.returncode == 0, result.stderr
    assert result.stdout.endswith("\n---\n")
    message = yaml.safe_load(result.stdout[:-len("---\n")])
    assert list(message) == list(Measurement.get_fields_and_field_types())
    assert message["sample_time"] == pytest.approx(5e-5) and message["sample"] > 0
    assert set(message["stamp"]) == {"sec", "nanosec"}
    csv = ros2(loop, "topic", "echo", topics.CONTROLLER_STATE, "--once", "--csv")
    fields = csv.stdout.rstrip("\n").split(",")
    # stamp is two fields, the (empty) weights sequence one: every other field of ControllerState is one value
    assert len(fields) == len(ControllerState.get_fields_and_field_types()) + 1, csv.stdout
    assert fields[3] == "pd" and float(fields[4]) == pytest.approx(1e-6)  # controller_type, qd of the step
    field = ros2(loop, "topic", "echo", topics.PLANT_STATE, "--once", "--field", "stamp")
    assert set(yaml.safe_load(field.stdout[:-len("---\n")])) == {"sec", "nanosec"}


def test_hz_reports_the_loop_rate(loop):
    proc = subprocess.Popen(_cmd("topic", "hz", topics.MEASUREMENT), env=loop, stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True, start_new_session=True)
    guard = threading.Timer(90, lambda: os.killpg(proc.pid, signal.SIGKILL))  # never hang on a silent hz
    guard.start()
    try:
        first = proc.stdout.readline()
        stats = proc.stdout.readline()
    finally:
        guard.cancel()
        if proc.poll() is None:
            os.killpg(proc.pid, signal.SIGINT)
        try:
            _, err = proc.communicate(timeout=60)
        except subprocess.TimeoutExpired:
            os.kill(proc.pid, signal.SIGUSR1)  # its stacks (faulthandler), to see where it hangs
            try:
                proc.communicate(timeout=5)
            except subprocess.TimeoutExpired:
                pass
            os.killpg(proc.pid, signal.SIGKILL)  # leave no hz behind on the domain, then fail
            _, err = proc.communicate()  # what it wrote, the stacks included
            raise AssertionError(f"ros2 topic hz still running 60 s after SIGINT; its stacks:\n{err}") from None
    assert first.startswith("average rate: "), (first, err)
    assert float(first.split()[2]) > 0
    assert stats.startswith("\tmin: ") and " window: " in stats
    assert "Traceback" not in err


def test_hz_ends_on_sigint_even_when_started_with_sigint_ignored(ros_domain):
    """A shell's background job starts with SIGINT ignored; the real ros2 (rclpy's handlers) still ends on it."""
    env = dict(os.environ, HDD_FORCE_ROS2CLI_LITE="1")
    proc = subprocess.Popen(_cmd("topic", "hz", "/nobody_publishes_this", "--spin-time", "0.5"), env=env,
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, start_new_session=True,
                            preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_IGN))
    try:
        line = proc.stderr.readline()  # its warning: up, and waiting for the topic
        assert "does not appear to be published yet" in line, line
        proc.send_signal(signal.SIGINT)
        _, err = proc.communicate(timeout=30)
    finally:
        if proc.poll() is None:
            os.killpg(proc.pid, signal.SIGKILL)
            proc.wait()
    assert proc.returncode == 2, (proc.returncode, err)  # as for a Ctrl-C (strategy.run_direct)
    assert "Traceback" not in err


def test_bad_inputs(loop):
    assert ros2(loop, "topic").returncode == 0  # help
    bad_window = ros2(loop, "topic", "hz", topics.MEASUREMENT, "--window", "0")
    assert bad_window.returncode == 2 and "value must be a positive integer" in bad_window.stderr
    bad_type = ros2(loop, "topic", "echo", topics.MEASUREMENT, "nope/msg/Nothing", "--once")
    assert (bad_type.returncode, bad_type.stderr) == (1, "The message type 'nope/msg/Nothing' is invalid\n")
