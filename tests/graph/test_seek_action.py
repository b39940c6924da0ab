"""The Seek action against a running plant + controller graph: a seek that settles, preemption, cancel,
a goal beyond the stroke (refused with a reason, the loop unharmed), all in one recorded run."""
from __future__ import annotations

import math
import os
import signal
import subprocess
import threading
import time

import numpy as np
import pytest
import rclpy
from action_msgs.msg import GoalStatus
from hdd_interfaces.action import Seek
from hdd_tools.bag import read_series
from hdd_tools.engine.run_config import build_run_config
from hdd_tools.rostools.graph_runner import run_graph
from rclpy.action import ActionClient

PITCH = 254e-9
WAIT = 120.0  # s: generous, the machine is shared


def _wait_for(predicate, what: str, timeout: float = WAIT) -> None:
    deadline = time.monotonic() + timeout
    while not predicate():
        assert time.monotonic() < deadline, f"timed out waiting for {what}"
        time.sleep(0.05)


class Client:
    def __init__(self) -> None:
        self.node = rclpy.create_node("seek_test_client")
        self.client = ActionClient(self.node, Seek, "/hdd/seek")
        self.executor = rclpy.executors.SingleThreadedExecutor()
        self.executor.add_node(self.node)
        assert self.client.wait_for_server(timeout_sec=WAIT)

    def _spin(self, future):
        self.executor.spin_until_future_complete(future, timeout_sec=WAIT)
        assert future.done(), "no answer from the action server"
        return future.result()

    def send(self, track: int, feedback: list | None = None):
        cb = None if feedback is None else (lambda msg: feedback.append(msg.feedback))
        return self._spin(self.client.send_goal_async(Seek.Goal(target_track=track), feedback_callback=cb))

    def result(self, handle):
        return self._spin(handle.get_result_async())

    def spin_until(self, predicate, what: str) -> None:
        deadline = time.monotonic() + WAIT
        while not predicate():
            assert time.monotonic() < deadline, f"timed out waiting for {what}"
            self.executor.spin_once(timeout_sec=0.05)


@pytest.fixture(scope="module")
def seek_run(tmp_path_factory):
    from hdd_tools.rostools.ros_domain import take_free_domain

    domain, fd = take_free_domain()
    os.environ["ROS_DOMAIN_ID"] = str(domain)
    run_dir = tmp_path_factory.mktemp("seek") / "run"
    # The action server is on by default (seek_action).
    cfg = build_run_config("step", "rise_nn", overrides=["num_samples:=5000000", "reference.target:=0.0"])
    result: dict = {}
    thread = threading.Thread(target=lambda: result.update(run=run_graph(cfg, run_dir, timeout=600)))
    thread.start()
    log = run_dir / "logs" / "plant.log"
    _wait_for(lambda: log.exists() and "starting" in log.read_text(), "the loop to start")
    rclpy.init()
    answers: dict = {}
    try:
        client = Client()
        answers["refused"] = client.send(20000)
        feedback: list = []
        handle = client.send(100, feedback)
        answers["seek"] = (handle, client.result(handle), feedback)
        # Preemption: a long seek, replaced by a short one once it is under way.
        first_feedback: list = []
        long = client.send(1100, first_feedback)
        client.spin_until(lambda: any(f.mode == "seek" for f in first_feedback), "the long seek to start")
        short = client.send(110)
        answers["preempted"] = client.result(long)
        answers["preempting"] = client.result(short)
        ros2 = lambda *a: subprocess.run(["ros2", "action", *a], capture_output=True, text=True, timeout=120)  # noqa: E731
        answers["list"] = ros2("list", "-t")
        answers["info"] = ros2("info", "/hdd/seek")
        answers["send_goal"] = ros2("send_goal", "/hdd/seek", "hdd_interfaces/action/Seek", "{target_track: 40}",
                                    "--feedback")
        # Cancel during a seek: it holds the track it was over.
        fb: list = []
        doomed = client.send(3000, fb)
        client.spin_until(lambda: any(f.mode == "seek" and f.track_error < 2500 for f in fb), "mid-seek")
        client._spin(doomed.cancel_goal_async())
        answers["canceled"] = client.result(doomed)
        ctrl_log = run_dir / "logs" / "controller.log"
        hold = answers["canceled"].result.target_position
        _wait_for(lambda: f"reference.target={hold!r}" in ctrl_log.read_text(), "the held track to be applied")
        client.node.destroy_node()
    finally:
        rclpy.shutdown()
        subprocess.run(["ros2", "param", "set", "/hdd_plant", "num_samples", "1"], capture_output=True,
                       timeout=60)
        thread.join(300)
        os.close(fd)
    assert "run" in result, "the run did not finish"
    return result["run"], answers


def test_a_seek_settles_with_feedback_and_its_metrics(seek_run):
    _, answers = seek_run
    handle, result, feedback = answers["seek"]
    assert handle.accepted
    assert result.status == GoalStatus.STATUS_SUCCEEDED
    r = result.result
    assert r.settled and r.message == "settled"
    assert r.target_position == pytest.approx(100 * PITCH)
    assert 0 < r.seek_time_read <= r.seek_time < 0.05
    assert r.switch_sample > r.start_sample and r.overshoot_tracks < 0.5
    assert r.peak_command == pytest.approx(3.0) and 0 < r.rms_command <= 3.0
    assert feedback and {f.mode for f in feedback} <= {"seek", "settle", "follow"}
    assert all(math.isfinite(f.track_error) and math.isfinite(f.velocity) for f in feedback)


def test_a_new_goal_preempts_the_running_one(seek_run):
    _, answers = seek_run
    assert answers["preempted"].status == GoalStatus.STATUS_ABORTED
    assert answers["preempted"].result.message == "preempted by a newer goal"
    assert answers["preempting"].status == GoalStatus.STATUS_SUCCEEDED
    assert answers["preempting"].result.settled
    assert answers["preempting"].result.target_position == pytest.approx(110 * PITCH)


def test_cancel_stops_the_seek_and_holds_the_current_track(seek_run):
    run, answers = seek_run
    canceled = answers["canceled"]
    assert canceled.status == GoalStatus.STATUS_CANCELED
    hold = canceled.result.target_position
    track = round(hold / PITCH)
    assert 110 < track < 3000 and "holding track" in canceled.result.message
    series = read_series(run.bag, ["/hdd/controller_state"])["/hdd/controller_state"]
    assert series["qd"][-1] == hold  # the follower holds that track ...
    assert abs(series["y"][-1] - hold) < 0.1 * PITCH  # ... and the head is on it


def test_a_goal_beyond_the_stroke_is_refused_with_a_reason_and_the_loop_is_unharmed(seek_run):
    run, answers = seek_run
    assert not answers["refused"].accepted
    log = (run.run_dir / "logs" / "controller.log").read_text()
    assert "seek goal refused: target" in log and "beyond the stroke" in log
    assert run.exit_codes["plant"] == 0
    k = read_series(run.bag, ["/hdd/command"])["/hdd/command"]["sample"]
    assert np.array_equal(k, np.arange(len(k)))  # every sample answered, in order


def test_ros2_action_list_info_and_send_goal(seek_run):
    _, answers = seek_run
    assert "/hdd/seek [hdd_interfaces/action/Seek]" in answers["list"].stdout
    assert "Action servers: 1\n    /_hdd_seek" in answers["info"].stdout
    out = answers["send_goal"].stdout
    assert answers["send_goal"].returncode == 0, answers["send_goal"].stderr
    assert "Goal accepted with ID" in out and "Feedback:" in out and "settled: True" in out
    assert out.rstrip().endswith("Goal finished with status: SUCCEEDED")


def test_the_action_topics_are_recorded_and_the_scorer_reads_the_seeks_as_the_action_reported_them(seek_run):
    from pathlib import Path

    from hdd_tools.bag import open_bag
    from hdd_tools.analysis.scorer import score_bag
    from rosbags.highlevel import AnyReader

    run, answers = seek_run
    topics = open_bag(run.bag).topics
    feedback, status = "/hdd/seek/_action/feedback", "/hdd/seek/_action/status"
    assert topics[feedback].type == "hdd_interfaces/action/Seek_FeedbackMessage" and topics[feedback].count > 0
    assert topics[status].type == "action_msgs/msg/GoalStatusArray" and topics[status].count > 0
    with AnyReader([Path(run.bag)]) as reader:  # an independent reader decodes the feedback from the bag's schema
        connection = next(c for c in reader.connections if c.topic == feedback)
        _, _, raw = next(reader.messages(connections=[connection]))
        assert reader.deserialize(raw, connection.msgtype).feedback.mode in ("seek", "settle", "follow")
    seeks = {s["start_sample"]: s for s in score_bag(run.bag)["seeks"]}
    handle, first, _ = answers["seek"]
    # The action's result comes from the servo's own running sums (seek_servo.py), the bag's from
    # evaluation.seek_metrics over the recorded controller state: two computations of the same definitions.
    for result in (first.result, answers["preempting"].result):
        scored = seeks[result.start_sample]
        assert scored["settled"] and scored["switch_sample"] == result.switch_sample
        assert scored["target_position"] == result.target_position
        for name in ("seek_time", "seek_time_read", "settle_time", "overshoot_tracks", "peak_command",
                     "rms_command"):
            assert scored[name] == pytest.approx(getattr(result, name), rel=1e-9, abs=1e-15), name
        assert scored["residual_samples"] > 0 and scored["residual_rms_tracks"] < 0.1
    assert seeks[first.result.start_sample]["goal_id"] == bytes(handle.goal_id.uuid).hex()
    assert seeks[answers["preempted"].result.start_sample]["target_position"] == pytest.approx(1100 * PITCH)


def test_seek_action_false_leaves_out_the_server_and_its_node(ros_domain):
    env = {**os.environ, "PYTHONUNBUFFERED": "1"}
    proc = subprocess.Popen(["ros2", "run", "hdd_controller_pkg", "rise_nn", "--ros-args", "-p", "seek_action:=false"],
                            stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True, start_new_session=True,
                            env=env)
    try:
        deadline = time.monotonic() + WAIT
        while "controller ready" not in (line := proc.stdout.readline()):
            assert line and time.monotonic() < deadline, "the controller did not start"
        # Both nodes would share the controller's one participant: once /hdd_controller is listed, so would be
        # /_hdd_seek if it existed.
        for _ in range(100):
            nodes = subprocess.run(["ros2", "node", "list", "-a"], capture_output=True, text=True, timeout=60).stdout
            if "/hdd_controller" in nodes.split():
                break
        assert "/hdd_controller" in nodes.split() and "/_hdd_seek" not in nodes
        actions = subprocess.run(["ros2", "action", "list"], capture_output=True, text=True, timeout=60)
        assert actions.returncode == 0 and actions.stdout == ""
    finally:
        proc.send_signal(signal.SIGINT)
        assert proc.wait(60) == 0
